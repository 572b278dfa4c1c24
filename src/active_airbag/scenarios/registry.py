"""Registry of named, versioned crash scenarios.

Keys are ``name-vN``; a bare name resolves to its newest version. A registered
scenario is never changed in place: a change of its behaviour gets a new
version so that results stay reproducible by key.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from ..crash.actuators import ActuatorParams
from ..crash.parameters import SimulationSettings
from ..crash.pulse import BarrierPulse
from ..crash.scenario import Scenario
from ..errors import ScenarioError

__all__ = ["DEFAULT_SCENARIO", "get_scenario", "register", "scenario_keys", "thesis_baseline"]

_REGISTRY: dict[str, Callable[[], Scenario]] = {}

DEFAULT_SCENARIO = "thesis-baseline-v1"


def register(factory: Callable[[], Scenario]) -> Callable[[], Scenario]:
    """Add a scenario factory to the registry under its scenario's key."""
    key = factory().key
    if key in _REGISTRY:
        raise ScenarioError(f"scenario {key!r} is registered twice")
    _REGISTRY[key] = factory
    return factory


def scenario_keys() -> list[str]:
    """All registered keys, sorted."""
    return sorted(_REGISTRY)


def get_scenario(name: str) -> Scenario:
    """The scenario registered under ``name`` (``name-vN``, or ``name`` for the newest).

    Raises
    ------
    ScenarioError
        If no scenario has that name.
    """
    if name in _REGISTRY:
        return _REGISTRY[name]()
    versions = [k for k in _REGISTRY if k.rsplit("-v", 1)[0] == name]
    if versions:
        newest = max(versions, key=lambda k: int(k.rsplit("-v", 1)[1]))
        return _REGISTRY[newest]()
    raise ScenarioError(f"unknown scenario {name!r}; known: {', '.join(scenario_keys())}")


@register
def thesis_baseline() -> Scenario:
    """US-NCAP 56 km/h, mid-size sedan, belted HIII 50th driver, conventional airbag."""
    return Scenario(
        name="thesis-baseline",
        version=1,
        description=(
            "US-NCAP 56 km/h full-frontal rigid barrier, mid-size sedan, belted Hybrid III 50th male driver, "
            "conventional driver airbag (inflator at 6 ms, vent 1.73e-3 m^2 at 24.5 ms, l0 = 0.44 m); "
            "calibrated to the thesis's baseline crash"
        ),
    )


@register
def thesis_baseline_noisy() -> Scenario:
    """The baseline with white noise on the head sensor (stands in for FE noise)."""
    base = thesis_baseline()
    return replace(
        base,
        name="thesis-baseline-noisy",
        description="the thesis baseline with 5 m/s^2 (1 sigma) white noise on the head accelerometer, seed 0",
        simulation=replace(base.simulation, sensor_noise_mps2=5.0, seed=0),
    )


@register
def thesis_baseline_20khz() -> Scenario:
    """The baseline at a 20 kHz control rate."""
    base = thesis_baseline()
    return replace(
        base,
        name="thesis-baseline-20khz",
        description="the thesis baseline with a 20 kHz control rate",
        simulation=SimulationSettings(control_dt_s=5e-5),
    )


@register
def frontal_barrier() -> Scenario:
    """The baseline's car and occupant on the structure-based barrier pulse (the envelope studies' base)."""
    return replace(
        thesis_baseline(),
        name="frontal-barrier",
        description=(
            "the thesis baseline's car, restraints and belted Hybrid III 50th driver on a full-frontal rigid "
            "barrier pulse from the car's front structure (BarrierPulse, 56 km/h by default), whose shape, "
            "duration and crush follow the impact speed"
        ),
        pulse=BarrierPulse(),
    )


@register
def thesis_baseline_finite() -> Scenario:
    """The baseline with a car's actuators: the finite defaults of :class:`ActuatorParams`."""
    return replace(
        thesis_baseline(),
        name="thesis-baseline-finite",
        description=(
            "the thesis baseline with a car's actuators: a 100 Hz vent valve stroking 10x the original area in "
            "10 ms after 0.5 ms dead time, an inflator stage with 1 ms lag, 4 kg/s and 30 g for the controlled phase"
        ),
        actuators=ActuatorParams(ideal=False),
    )


@register
def frontal_barrier_finite() -> Scenario:
    """The envelope studies' base with a car's actuators (the finite defaults)."""
    return replace(
        frontal_barrier(),
        name="frontal-barrier-finite",
        description="the frontal-barrier scenario with the finite default actuators of thesis-baseline-finite",
        actuators=ActuatorParams(ideal=False),
    )
