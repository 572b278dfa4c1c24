"""What the actuators must do: output switching's HIC36 against the vent's bandwidth and rate and the gas budget.

The thesis concludes that "the actuators must have a large bandwidth with
relatively large amplitude". :func:`actuator_requirements` makes that
quantitative on one crash: from the scenario's finite actuators, or the
default ones (:class:`~active_airbag.crash.actuators.ActuatorParams` with ``ideal=False``),
it varies one property at a time (the vent's bandwidth, its rate limit, the
inflator's gas budget, a staged inflator's number of charges), runs output switching with the same controllers and
reference each time (compiled loop), and reports HIC36, the closest approach
and the *benefit*: the share of the ideal actuators' HIC36 reduction that is
kept, (HIC_conventional - HIC) / (HIC_conventional - HIC_ideal). The
bandwidth (and rate) below which the benefit is lost is the lowest value tried
that keeps at least half of it.

The study's controllers are designed as the thesis does, on models identified
with ideal actuators. :func:`actuator_aware_hic36` designs them instead on the
models identified through the finite actuators (what the controller really
drives: each step through the actuators around the operating point): the tuner must
then give up bandwidth for stability, and the loop loses part of its benefit.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ..constants import GRAVITY_MPS2
from ..controllers.loopshaping import LoopShapingController
from ..controllers.strategies import OutputSwitching
from ..crash.actuators import ActuatorParams
from ..crash.model import CrashModel
from ..evaluation import summarize
from ..reference import ReferenceProfile
from .dual import DualInputLoop

__all__ = [
    "ActuatorPoint",
    "ActuatorRequirements",
    "ActuatorStudy",
    "actuator_aware_hic36",
    "actuator_requirements",
    "study_actuators",
]

BANDWIDTHS_HZ = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0)
RATES_M2_PER_S = (0.05, 0.1, 0.2, 0.5, 1.0, 1.7, 5.0)
BUDGETS_KG = (0.0, 0.005, 0.01, 0.02, 0.03, 0.05)
STAGES = (1, 2, 4)
"""A staged inflator of this many charges instead of the throttled one."""


@dataclass(frozen=True)
class ActuatorPoint:
    """One run of the study: the property varied, its value, and what output switching achieved."""

    varied: str
    value: float
    hic36: float
    min_head_wheel_distance_m: float
    wheel_contact: bool
    benefit: float


@dataclass(frozen=True, eq=False)
class ActuatorRequirements:
    """The study's runs, the reference points and the bandwidth below which the benefit is lost."""

    conventional_hic36: float
    ideal_hic36: float
    default_hic36: float
    points: tuple[ActuatorPoint, ...]

    def least(self, varied: str) -> float | None:
        """The lowest value tried of ``varied`` that keeps at least half of the ideal actuators' benefit."""
        keep = [p.value for p in self.points if p.varied == varied and p.benefit >= 0.5]
        return min(keep) if keep else None

    @property
    def least_bandwidth_hz(self) -> float | None:
        """The lowest vent bandwidth tried that keeps at least half of the ideal actuators' benefit."""
        return self.least("vent_bandwidth_hz")

    @property
    def least_rate_m2_per_s(self) -> float | None:
        """The lowest vent rate limit tried that keeps at least half of the ideal actuators' benefit."""
        return self.least("vent_rate_m2_per_s")

    def to_json(self) -> dict[str, object]:
        """``airbag actuators --json``."""
        return {
            "conventional_hic36": self.conventional_hic36,
            "ideal_hic36": self.ideal_hic36,
            "default_hic36": self.default_hic36,
            "default_reduction_percent": 100.0 * (1.0 - self.default_hic36 / self.conventional_hic36),
            "least_bandwidth_hz": self.least_bandwidth_hz,
            "least_rate_m2_per_s": self.least_rate_m2_per_s,
            "points": [dataclasses.asdict(p) for p in self.points],
        }


def actuator_requirements(
    model: CrashModel,
    inflator: LoopShapingController,
    vent: LoopShapingController,
    reference: ReferenceProfile,
    *,
    dead_zone_mps2: float = 2.0 * GRAVITY_MPS2,
    bandwidths_hz: Sequence[float] = BANDWIDTHS_HZ,
    rates_m2_per_s: Sequence[float] = RATES_M2_PER_S,
    budgets_kg: Sequence[float] = BUDGETS_KG,
    stages: Sequence[int] = STAGES,
) -> ActuatorRequirements:
    """Output switching on ``model``'s crash as each property varies from the scenario's finite actuators.

    Those of the scenario's ``[actuators]`` when it sets finite ones, else the finite defaults.

    Parameters
    ----------
    model : CrashModel
        The embedded crash model (its scenario's actuators are the base).
    inflator, vent : LoopShapingController
        The two controllers, designed on ideal actuators.
    reference : ReferenceProfile
        The head deceleration to track [m/s^2].
    dead_zone_mps2 : float
        Output switching's dead zone [m/s^2] (2 g).
    bandwidths_hz : sequence of float
        Vent actuator bandwidths tried [Hz].
    rates_m2_per_s : sequence of float
        Vent area rate limits tried [m^2/s].
    budgets_kg : sequence of float
        Gas budgets for the controlled phase tried [kg].
    stages : sequence of int
        Inflator charge counts tried (0 is a throttled inflator).

    Returns
    -------
    ActuatorRequirements
        The conventional, ideal-actuator and base HIC36, and per property and
        value its HIC36, closest approach, wheel contact and the share of the
        ideal actuators' benefit it keeps.
    """
    own = model.scenario.actuators
    base = own if not own.ideal else ActuatorParams(ideal=False)

    def run(actuators: ActuatorParams) -> tuple[float, float, bool]:
        loop = DualInputLoop(
            inflator,
            vent,
            OutputSwitching(dead_zone_mps2),
            reference,
            model.info.vent_reference_m2,
            actuators=actuators,
        )
        s = summarize(loop.run_on(model))
        return s.hic36, s.min_head_wheel_distance_m, s.wheel_contact

    conventional = summarize(model.simulate()).hic36
    ideal = run(ActuatorParams())[0]
    default = run(base)[0]
    points = []
    for field, values in (
        ("vent_bandwidth_hz", bandwidths_hz),
        ("vent_rate_m2_per_s", rates_m2_per_s),
        ("inflator_budget_kg", budgets_kg),
        ("inflator_stages", stages),
    ):
        for value in values:
            changes: dict[str, Any] = {field: int(value) if field == "inflator_stages" else float(value)}
            hic, gap, contact = run(dataclasses.replace(base, **changes))
            benefit = (conventional - hic) / (conventional - ideal) if conventional != ideal else 1.0
            points.append(ActuatorPoint(field, float(value), hic, gap, contact, benefit))
    return ActuatorRequirements(
        conventional_hic36=conventional, ideal_hic36=ideal, default_hic36=default, points=tuple(points)
    )


def actuator_aware_hic36(
    model: CrashModel, reference: ReferenceProfile, *, dead_zone_mps2: float = 2.0 * GRAVITY_MPS2
) -> tuple[float, tuple[LoopShapingController, LoopShapingController]]:
    """Output switching's HIC36 with controllers designed on models identified through the finite actuators.

    Parameters
    ----------
    model : CrashModel
        The crash; its scenario's finite ``[actuators]``, or the finite defaults.
    reference : ReferenceProfile
        The reference to track.
    dead_zone_mps2 : float
        Output switching's dead zone [m/s^2].

    Returns
    -------
    (float, (LoopShapingController, LoopShapingController))
        HIC36 [-], and the inflator's and the vent's controllers.
    """
    from ..controllers.design import design_input
    from ..sysid import InflatorChannel, VentChannel

    own = model.scenario.actuators
    actuated = CrashModel(
        dataclasses.replace(model.scenario, actuators=own if not own.ideal else ActuatorParams(ideal=False))
    )
    baseline = actuated.simulate()
    pair = tuple(
        design_input(actuated, ch, baseline=baseline).design.controller for ch in (InflatorChannel(), VentChannel())
    )
    loop = DualInputLoop(
        pair[0],
        pair[1],
        OutputSwitching(dead_zone_mps2),
        reference,
        actuated.info.vent_reference_m2,
        actuators=actuated.scenario.actuators,
    )
    return summarize(loop.run_on(actuated)).hic36, (pair[0], pair[1])


@dataclass(frozen=True, eq=False)
class ActuatorStudy:
    """What output switching asks of the actuators on one crash (``airbag actuators``).

    Attributes
    ----------
    requirements : ActuatorRequirements
        HIC36 against the vent's bandwidth and rate, the gas budget and the inflator's stages.
    aware_hic36 : float
        Output switching's HIC36 with controllers designed on models identified through the finite actuators.
    aware_controllers : tuple of LoopShapingController
        Those controllers, the inflator's and the vent's.
    """

    requirements: ActuatorRequirements
    aware_hic36: float
    aware_controllers: tuple[LoopShapingController, LoopShapingController]

    def to_json(self) -> dict[str, object]:
        """The requirements' figures, the actuator-aware HIC36 and its controllers."""
        c_infl, c_vent = self.aware_controllers
        return {
            **self.requirements.to_json(),
            "actuator_aware_hic36": self.aware_hic36,
            "actuator_aware_controllers": {"inflator": dataclasses.asdict(c_infl), "vent": dataclasses.asdict(c_vent)},
        }


def study_actuators(
    model: CrashModel,
    *,
    dead_zone_mps2: float = 2.0 * GRAVITY_MPS2,
    target_bandwidth_hz: float = 200.0,
    automatic_tuning: bool = True,
) -> ActuatorStudy:
    """Output switching, designed on ``model``'s own crash, against the actuators (:class:`ActuatorStudy`).

    Parameters
    ----------
    model : CrashModel
        The crash.
    dead_zone_mps2 : float
        Output switching's dead zone [m/s^2].
    target_bandwidth_hz, automatic_tuning
        As in :func:`~active_airbag.controllers.design.design_inputs`.

    Returns
    -------
    ActuatorStudy
        The requirements and the actuator-aware design's HIC36.
    """
    from ..controllers.design import design_inputs
    from ..reference import design_reference

    baseline = model.simulate()
    reference = design_reference(baseline)
    designs = design_inputs(
        model,
        ["inflator", "vent"],
        baseline=baseline,
        target_bandwidth_hz=target_bandwidth_hz,
        automatic_tuning=automatic_tuning,
    )
    requirements = actuator_requirements(
        model,
        designs["inflator"].design.controller,
        designs["vent"].design.controller,
        reference,
        dead_zone_mps2=dead_zone_mps2,
    )
    aware, controllers = actuator_aware_hic36(model, reference, dead_zone_mps2=dead_zone_mps2)
    return ActuatorStudy(requirements=requirements, aware_hic36=aware, aware_controllers=controllers)
