"""Actuator inputs: inflator mass flow phi_in(t) and vent area A_v(t).

Inputs reach the model once per control period and are held over it (zero-order
hold), which is how the thesis's Simulink-MADYMO co-simulation feeds them. A
time table is sampled at the control instants, either holding the last table
value (``interpolation="hold"``, a staircase as in a MADYMO time table) or
interpolating linearly between table rows (``"linear"``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..signals import InputSchedule, Interpolation
from .parameters import OriginalInputs
from .tables import read_time_table

__all__ = ["InputSchedule", "Interpolation", "load_inputs_csv", "original_inputs", "schedule_warnings"]

FloatArray = NDArray[np.float64]


def _stage(params: OriginalInputs, t: np.ndarray, fire_s: float) -> np.ndarray:
    """The mass flow of the whole charge M fired at ``fire_s``: the gamma-shaped tank-test curve [kg/s]."""
    tau = np.maximum(t - fire_s, 0.0) / params.inflator_time_constant_s
    k = params.inflator_shape
    shape = tau ** (k - 1.0) * np.exp(-tau) / (math.gamma(k) * params.inflator_time_constant_s)
    return params.inflator_gas_mass_kg * np.where(t > fire_s, shape, 0.0)


def original_inputs(params: OriginalInputs, *, dt_s: float = 1e-4, end_time_s: float = 0.3) -> InputSchedule:
    """The conventional airbag's schedules (thesis figure 1.3a-b) as a table.

    phi_in follows the gamma-shaped tank-test curve of
    :class:`~active_airbag.crash.parameters.OriginalInputs` (with a second
    stage, its share of the gas on the same curve, delayed), A_v steps to the
    vent area at the vent-opening time.

    Parameters
    ----------
    params : OriginalInputs
        The inflator's curve and the vent.
    dt_s : float
        The table's interval [s].
    end_time_s : float
        Its last instant [s].

    Returns
    -------
    InputSchedule
        Inflator mass flow [kg/s] and vent area [m^2], held between instants.
    """
    t = np.arange(0.0, end_time_s + 0.5 * dt_s, dt_s)
    share = params.inflator_stage2_share
    phi = (1.0 - share) * _stage(params, t, params.inflator_fire_time_s)
    if share > 0.0:
        phi = phi + share * _stage(params, t, params.inflator_fire_time_s + params.inflator_stage2_delay_s)
    vent = np.where(t >= params.vent_open_time_s - 1e-12, params.vent_area_m2, 0.0)
    return InputSchedule(time_s=t, inflator_kg_per_s=phi, vent_area_m2=vent, interpolation="hold")


_COLUMNS = ("t_s", "inflator_kg_per_s", "vent_area_m2")


def schedule_warnings(schedule: InputSchedule, end_time_s: float) -> tuple[str, ...]:
    """One-line warnings for an input table that hardly acts within a run ending at ``end_time_s``.

    A table none of whose rows falls within the run is held at its first or
    last row throughout; one with a single row inside, of several, mostly
    lies outside (times in ms instead of s show this way).
    """
    t = np.asarray(schedule.time_s, dtype=float)
    inside = int(np.count_nonzero((t >= 0.0) & (t <= end_time_s)))
    span = f"its rows span {t[0] * 1e3:g}-{t[-1] * 1e3:g} ms, the run 0-{end_time_s * 1e3:g} ms"
    if inside == 0:
        held = "first" if t[0] > end_time_s else "last"
        return (f"no row of the inputs table falls within the run ({span}): its {held} row holds throughout",)
    if inside == 1 and t.size > 1:
        return (f"only 1 of the {t.size} rows of the inputs table falls within the run ({span}; times in s?)",)
    return ()


def load_inputs_csv(path: str | Path, *, interpolation: Interpolation = "linear") -> InputSchedule:
    """Read an input table from CSV with columns ``t_s, inflator_kg_per_s, vent_area_m2``.

    Raises
    ------
    InputFileError
        Unreadable file, missing columns, non-numeric or non-finite cells,
        negative flows or areas, or time that does not strictly increase.
    """
    data = read_time_table(path, label="inputs file", columns=[(c,) for c in _COLUMNS], nonnegative=_COLUMNS[1:])
    return InputSchedule(
        time_s=data["t_s"],
        inflator_kg_per_s=data["inflator_kg_per_s"],
        vent_area_m2=data["vent_area_m2"],
        interpolation=interpolation,
    )
