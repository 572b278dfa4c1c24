"""A plant's contract, checked: :func:`check_plant` runs any plant through the :class:`~.plant.Plant` protocol.

The workflow (identification, design, the loops, studies, the report) relies
on a few promises every plant makes; a plant of one's own (an FMU, a wrapper
around another crash code) is checked against them with one call, as
Gymnasium's ``check_env`` checks an environment:

* ``info`` is a :class:`~active_airbag.plant.PlantInfo` with a control
  period > 0, an end time of at least two periods, an ambient pressure and a
  vent reference area > 0, a head-wheel distance > 0 and a known dummy;
* ``instants()`` are 0, dt, ..., end, and ``instants(end)`` follows ``end``;
* ``original_inputs()`` is an :class:`~active_airbag.signals.InputSchedule`
  (finite values >= 0 by construction);
* ``start()`` gives a run whose measurement at t = 0 has the full output
  vector (``len(Output)``, finite where the plant reports a signal, NaN
  where it does not) and the head sensor; each ``step`` advances one
  control period, the last returns None, and ``finish`` gives a
  :class:`~active_airbag.plant.SimulationResult` on those instants with the
  inputs it was stepped with;
* two runs from ``start`` are independent and, with the same seed, equal;
* ``simulate()`` gives the same run as stepping the original inputs.

Each broken promise is one line of the :class:`PlantCheckError` raised,
naming what was expected and what was found.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import AirbagError
from .injury.limits import LIMITS
from .plant import Measurement, Plant, PlantInfo, RunOptions, SimulationResult
from .signals import InputSchedule, Output

__all__ = ["PlantCheckError", "check_plant"]


class PlantCheckError(AirbagError, AssertionError):
    """A plant broke its contract; the message lists every broken promise, one a line."""


def _info_problems(info: object) -> list[str]:
    if not isinstance(info, PlantInfo):
        return [f"info is a {type(info).__name__}: must be a PlantInfo"]
    out = []
    for name in ("control_dt_s", "ambient_pressure_pa", "vent_reference_m2", "initial_head_wheel_distance_m"):
        value = getattr(info, name)
        if not (math.isfinite(value) and value > 0.0):
            out.append(f"info.{name} = {value!r}: must be a finite number > 0")
    if not (math.isfinite(info.end_time_s) and info.end_time_s >= 2 * info.control_dt_s):
        out.append(f"info.end_time_s = {info.end_time_s!r}: must be at least two control periods")
    if info.dummy not in LIMITS:
        out.append(f"info.dummy = {info.dummy!r}: must be one of {', '.join(sorted(LIMITS))}")
    if not (math.isfinite(info.bottomed_thickness_m) and info.bottomed_thickness_m >= 0.0):
        out.append(f"info.bottomed_thickness_m = {info.bottomed_thickness_m!r}: must be a finite number >= 0")
    return out


def _instants_problems(plant: Plant, dt: float, end_s: float) -> list[str]:
    t = np.asarray(plant.instants(end_s), dtype=float)
    n = round(end_s / dt)
    want = np.arange(n + 1) * dt
    if t.shape != want.shape or not np.allclose(t, want, rtol=0.0, atol=1e-9 * dt):
        return [f"instants({end_s!r}) has {t.size} instants from {t[:1]} to {t[-1:]}: must be 0, dt, ..., {end_s!r} s"]
    return []


def _inputs_problems(inputs: object) -> list[str]:
    if not isinstance(inputs, InputSchedule):  # an InputSchedule holds finite values >= 0 by construction
        return [f"original_inputs() is a {type(inputs).__name__}: must be an InputSchedule"]
    return []


def _stepped(plant: Plant, inputs: InputSchedule, options: RunOptions) -> tuple[SimulationResult | None, list[str]]:
    """Step the plant through a run with ``inputs``; the result and the broken promises."""
    out: list[str] = []
    t = plant.instants(options.end_time_s)
    phi, vent = inputs.sample(t)
    run = plant.start(options)
    m: Measurement | None = run.measurement()
    for k in range(t.size):
        if m is None:
            return None, [f"step {k}: the run ended after {k} of {t.size} instants"]
        if not math.isclose(m.time_s, float(t[k]), rel_tol=0.0, abs_tol=1e-9 * float(t[1])):
            return None, [f"measurement {k}: time_s = {m.time_s!r}, must be the instant {float(t[k])!r} s"]
        y = np.asarray(m.outputs)
        if y.shape != (len(Output),):
            return None, [f"measurement {k}: outputs of shape {y.shape}, must be ({len(Output)},) (indexed by Output)"]
        if np.any(np.isinf(y)):
            out.append(f"measurement {k}: outputs hold inf at {list(np.nonzero(np.isinf(y))[0])}: finite or NaN only")
        if k == 0 and not math.isfinite(m.head_accel_mps2):
            out.append("measurement 0: head_accel_mps2 is not finite: the head sensor must be read")
        m = run.step(float(phi[k]), float(vent[k]))
        if out:
            return None, out
    if m is not None:
        return None, [f"step {t.size - 1}: the last step returned a measurement, must return None"]
    result = run.finish()
    if not isinstance(result, SimulationResult):
        return None, [f"finish() is a {type(result).__name__}: must be a SimulationResult"]
    if result.time_s.shape != t.shape or not np.allclose(result.time_s, t):
        out.append("finish(): time_s is not the run's instants")
    elif not (np.allclose(result.inflator_kg_per_s, phi) and np.allclose(result.vent_area_m2, vent)):
        out.append("finish(): inflator_kg_per_s / vent_area_m2 are not the inputs the run was stepped with")
    if result.outputs.shape != (t.size, len(Output)):
        out.append(f"finish(): outputs of shape {result.outputs.shape}, must be ({t.size}, {len(Output)})")
    return result, out


def check_plant(plant: Plant, *, end_time_s: float | None = None) -> None:
    """Check that ``plant`` keeps the plant protocol's promises (module docstring).

    Parameters
    ----------
    plant : Plant
        The plant to check (the embedded model, an FMU plant, one's own).
    end_time_s : float, optional
        The runs' end [s]; 20 control periods by default (a short check).

    Raises
    ------
    PlantCheckError
        Every broken promise, one a line.
    """
    info = plant.info
    problems = _info_problems(info)
    if problems:
        raise PlantCheckError("plant check failed:\n" + "\n".join(problems))
    end = 20 * info.control_dt_s if end_time_s is None else end_time_s
    problems += _instants_problems(plant, info.control_dt_s, end)
    inputs = plant.original_inputs()
    problems += _inputs_problems(inputs)
    if problems or not isinstance(inputs, InputSchedule):
        raise PlantCheckError("plant check failed:\n" + "\n".join(problems))
    options = RunOptions(end_time_s=end, seed=info.seed)
    first, found = _stepped(plant, inputs, options)
    problems += found
    if first is not None:
        second, found = _stepped(plant, inputs, options)
        problems += found
        same = second is not None and np.array_equal(first.outputs, second.outputs, equal_nan=True)
        if second is not None and not same:
            problems.append("two runs with the same seed differ: runs must be independent and repeatable")
        whole = plant.simulate(inputs, end_time_s=end, seed=info.seed)
        if not np.allclose(whole.outputs, first.outputs, rtol=1e-9, atol=1e-9, equal_nan=True):
            problems.append("simulate() differs from stepping the same inputs: both must give the same run")
    if problems:
        raise PlantCheckError("plant check failed:\n" + "\n".join(problems))
