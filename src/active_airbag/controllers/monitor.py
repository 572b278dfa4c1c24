"""A monitor of the active loop's signals and actuators, and the fallback it triggers.

A feedback-controlled airbag must not make a crash worse when a sensor or an
actuator fails (:mod:`active_airbag.crash.sensors`). The monitor checks,
each control period inside the control window:

1. *range*: the head sensor beyond ``max_accel_mps2`` (no belted occupant's
   head decelerates that hard in a survivable crash);
2. *jump*: the head sensor changing in one period by more than
   ``max_jerk_mps3`` dt beyond what the estimate changes by (a dropout or a
   connector fault jumps; the head itself can also change its
   deceleration by tens of g within 0.1 ms when a contact engages, as the
   5th female's head does at 96 ms at 64 km/h, but then the estimate jumps
   with it);
3. *stuck*: the head sensor repeating its value exactly for ``stuck_s``
   while the estimate moves by more than 1 g (a live accelerometer never
   repeats a reading bit for bit);
4. *residual*: the head sensor and the estimate from the car's other signals
   (:mod:`active_airbag.estimation`, analytic redundancy) apart by more
   than ``residual_mps2`` + ``residual_share`` |estimate| for
   ``persist_s`` while the estimator agrees with the bag pressure (check 6
   holds; otherwise it is the estimator's model that is wrong, not the
   sensor) (bias, drift, gain, saturation, noise);
5. *vent*: the vent valve's position sensor and the position the actuator
   model expects for the commands apart by more than ``vent_mismatch_m2`` +
   ``vent_mismatch_share`` of it for ``persist_s`` (slow, jammed valves);
6. *pressure*: the bag pressure and the estimator's prediction from the
   commanded inflow (and the vent's measured position) apart by more than
   ``pressure_innovation_pa`` for ``persist_s`` (a late or weak inflator).

What the loop does once a check trips, for the rest of the crash (each
step down is kept; a later trip can only step further down):

* a head sensor check (1-4): the head sensor is blamed and the loop goes
  on with the *estimate* fed back (``"estimated"``); the controllers keep
  their state;
* the pressure check (6) while the vent's position agrees: the inflator is
  blamed; it is switched off and the vent's controller goes on alone
  (``"vent-only"``);
* the vent check (5): the vent is blamed; it is commanded wide open and the
  inflator's controller goes on alone (``"inflator-only"``: it adds gas
  only when the head decelerates less than the reference, so a jammed-open
  or slow vent does not let the head through the bag unopposed);
* both actuators blamed, a single-input loop whose only actuator failed, or
  the estimate fed back lost (the estimator's model left its physical
  range, ``"estimator"``; also without a monitor): the controllers stop and
  the actuators are commanded the conventional airbag's own schedule, its
  inflator and its vent (``"conventional"``).

Falling back straight to the conventional schedule is not safe once the
loop has acted: measured on the baseline, after output switching has added
gas at 35-40 ms, the conventional schedule from 40 ms gives HIC36 690-1150
(conventional airbag: 585), since the bag then holds more gas than the
conventional one and vents it through the smaller vent; the steps above
keep the healthy part of the loop working (docs/faults.md).

The thresholds were checked on the fault-free runs of the baseline and the
envelope's eight corners (causal reference), none of which trips: there the
largest residual beyond 25 % of the estimate is 0.82 g (threshold 8 g) and
the largest jump beyond the estimate's 3.2 g in one period (threshold 5 g,
the tightest margin; a false alarm there costs little, since the loop then
goes on with the estimate, within a few per cent of the head sensor's HIC36).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._compile import compiled
from .._validation import bounded, validate
from ..constants import GRAVITY_MPS2 as G

__all__ = [
    "ESTIMATOR_LOST",
    "FALLBACKS",
    "FALLBACK_CONVENTIONAL",
    "FALLBACK_ESTIMATED",
    "FALLBACK_INFLATOR_ONLY",
    "FALLBACK_NONE",
    "FALLBACK_VENT_ONLY",
    "FIRST_ACTUATOR_CHECK",
    "MONITOR_REASONS",
    "MonitorParams",
    "fallback_level",
    "monitor_state",
    "monitor_step",
]

MONITOR_REASONS = ("", "range", "jump", "stuck", "residual", "vent", "pressure", "estimator")
"""What tripped the monitor, by code (0: nothing; 7: the estimate fed back was lost)."""

ESTIMATOR_LOST = 7
"""The loop fed back the estimate and the estimator was lost (its model left the physical range)."""

FALLBACKS = ("", "estimated", "vent-only", "inflator-only", "conventional")
"""Where a monitored loop ended (module docstring); empty: it did not fall back."""
FALLBACK_NONE, FALLBACK_ESTIMATED, FALLBACK_VENT_ONLY, FALLBACK_INFLATOR_ONLY, FALLBACK_CONVENTIONAL = range(5)
FIRST_ACTUATOR_CHECK = 5
"""Codes from here on blame an actuator (5 the vent, 6 the inflator); below, the head sensor."""
_VENT_CHECK = 5

# vector: [max accel, max jump per period, stuck periods, residual abs, residual share, persist periods,
#          vent abs, vent share, pressure]
# state:  [last reading, have last, stuck count, estimate at stuck start, residual count, vent count, pressure count,
#          last estimate]
_AMAX, _JUMP, _NSTUCK, _RABS, _RREL, _NPERSIST, _VABS, _VREL, _PINN = range(9)
_LAST, _HAVE, _STUCKN, _STUCKE, _RESN, _VENTN, _PRESN, _LASTE = range(8)
_ONE_G = G


@dataclass(frozen=True, kw_only=True)
class MonitorParams:
    """Thresholds of the monitor's checks (module docstring).

    Attributes
    ----------
    max_accel_mps2 : float
        Largest plausible head acceleration [m/s^2].
    max_jerk_mps3 : float
        Largest change of the head sensor per second beyond the estimate's [m/s^3].
    stuck_s : float
        How long an exactly repeated reading is tolerated [s].
    residual_mps2, residual_share : float
        Tolerated gap between the head sensor and the estimate [m/s^2] and
        its share of the estimate [-].
    persist_s : float
        How long a residual, vent or pressure gap must last to trip [s].
    vent_mismatch_m2, vent_mismatch_share : float
        Tolerated gap between the vent's position and the expected one [m^2], [-].
    pressure_innovation_pa : float
        Tolerated gap between the bag pressure and the estimator's prediction [Pa].
    """

    max_accel_mps2: float = bounded(150.0 * G, low=0.0, low_open=True, doc="largest plausible head accel [m/s^2]")
    max_jerk_mps3: float = bounded(5.0 * G / 1.0e-4, low=0.0, low_open=True, doc="largest change per s [m/s^3]")
    stuck_s: float = bounded(1.0e-3, low=0.0, low_open=True, doc="longest exactly repeated reading [s]")
    residual_mps2: float = bounded(8.0 * G, low=0.0, doc="tolerated sensor-estimate gap [m/s^2]")
    residual_share: float = bounded(0.25, low=0.0, doc="tolerated gap, share of the estimate [-]")
    persist_s: float = bounded(2.0e-3, low=0.0, doc="how long a gap must last to trip [s]")
    vent_mismatch_m2: float = bounded(2.0e-4, low=0.0, doc="tolerated vent position gap [m^2]")
    vent_mismatch_share: float = bounded(0.2, low=0.0, doc="tolerated vent gap, share of the expected [-]")
    pressure_innovation_pa: float = bounded(8000.0, low=0.0, low_open=True, doc="tolerated pressure gap [Pa]")

    def __post_init__(self) -> None:
        validate(self, "monitor")

    def vector(self, dt_s: float) -> np.ndarray:
        """These thresholds at control period ``dt_s`` as numbers for :func:`monitor_step`."""
        return np.array(
            [
                self.max_accel_mps2,
                self.max_jerk_mps3 * dt_s,
                float(max(round(self.stuck_s / dt_s), 1)),
                self.residual_mps2,
                self.residual_share,
                float(max(round(self.persist_s / dt_s), 1)),
                self.vent_mismatch_m2,
                self.vent_mismatch_share,
                self.pressure_innovation_pa,
            ]
        )


@compiled()
def fallback_level(level: int, code: int) -> int:
    """The loop's fallback after check ``code`` trips at fallback ``level`` (module docstring)."""
    if code < _VENT_CHECK:
        return FALLBACK_ESTIMATED if level == FALLBACK_NONE else level
    blamed = FALLBACK_INFLATOR_ONLY if code == _VENT_CHECK else FALLBACK_VENT_ONLY
    if level in (FALLBACK_NONE, FALLBACK_ESTIMATED, blamed):
        return blamed
    return FALLBACK_CONVENTIONAL


@compiled()
def monitor_state() -> np.ndarray:
    """A fresh monitor state."""
    return np.zeros(8)


@compiled()
def _persist(s: np.ndarray, slot: int, bad: bool, periods: float) -> bool:
    s[slot] = s[slot] + 1.0 if bad else 0.0
    return s[slot] >= periods


@compiled()
def monitor_step(
    m: np.ndarray,
    s: np.ndarray,
    reading: float,
    estimate: float,
    vent_position: float,
    vent_expected: float,
    pressure_gap: float,
    sensor: bool,
) -> int:
    """One period of the checks (module docstring); the code of the first that trips (0: none).

    ``sensor``: whether the head sensor is checked (checks 1-4); not once
    the loop has fallen back (the estimate is then not trusted to judge it,
    or is itself fed back).
    """
    code = 0
    if sensor and abs(reading) > m[_AMAX]:
        code = 1
    if sensor and s[_HAVE] != 0.0:
        change = abs(reading - s[_LAST])
        if abs((reading - s[_LAST]) - (estimate - s[_LASTE])) > m[_JUMP]:
            code = 2
        if change == 0.0:
            if s[_STUCKN] == 0.0:
                s[_STUCKE] = estimate
            s[_STUCKN] += 1.0
            if code == 0 and s[_STUCKN] >= m[_NSTUCK] and abs(estimate - s[_STUCKE]) > _ONE_G:
                code = 3
        else:
            s[_STUCKN] = 0.0
    s[_LAST] = reading
    s[_LASTE] = estimate
    s[_HAVE] = 1.0
    consistent = abs(pressure_gap) <= m[_PINN]  # the estimator agrees with the car's signals: it may judge the sensor
    gap = sensor and consistent and abs(reading - estimate) > m[_RABS] + m[_RREL] * abs(estimate)
    if _persist(s, _RESN, gap, m[_NPERSIST]) and code == 0:
        code = 4
    vgap = abs(vent_position - vent_expected) > m[_VABS] + m[_VREL] * abs(vent_expected)
    if _persist(s, _VENTN, vgap, m[_NPERSIST]):
        code = 5
    if _persist(s, _PRESN, abs(pressure_gap) > m[_PINN], m[_NPERSIST]):
        code = 6  # the car's signals disagree with the estimator: an actuator, whatever the head sensor says
    return code
