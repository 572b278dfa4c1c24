"""A monitor of the active loop's signals and actuators, and the fallback it triggers.

A feedback-controlled airbag must not make a crash worse when a sensor or an
actuator fails (:mod:`active_airbag.crash.sensors`). The monitor checks,
each control period inside the control window:

1. *range*: the head sensor beyond ``max_accel_mps2`` (no belted occupant's
   head decelerates that hard in a survivable crash);
2. *jump*: the head sensor changing by more than ``max_jerk_mps3`` dt in
   one period (the head is a 4-5 kg mass on a compliant neck and bag; a
   dropout or a connector fault jumps);
3. *stuck*: the head sensor repeating its value exactly for ``stuck_s``
   while the estimate moves by more than 1 g (a live accelerometer never
   repeats a reading bit for bit);
4. *residual*: the head sensor and the estimate from the car's other signals
   (:mod:`active_airbag.estimation`, analytic redundancy) apart by more
   than ``residual_mps2`` + ``residual_share`` |estimate| for
   ``persist_s`` (bias, drift, gain, saturation, noise);
5. *vent*: the vent valve's position sensor and the position the actuator
   model expects for the commands apart by more than ``vent_mismatch_m2`` +
   ``vent_mismatch_share`` of it for ``persist_s`` (slow, jammed valves);
6. *pressure*: the bag pressure and the estimator's prediction from the
   commanded inflow apart by more than ``pressure_innovation_pa`` for
   ``persist_s`` (a late or weak inflator, a jammed vent).

What the loop does once a check trips, for the rest of the crash:

* a head sensor check (1-4) while the car's signals agree with the
  estimator (the pressure check holds): the head sensor is blamed and the
  loop goes on with the *estimate* fed back (``"estimated"``); the
  controllers keep their state;
* an actuator check (5-6), also after the first fallback: the controllers
  stop and the actuators are commanded the conventional airbag's own
  schedule, its inflator and its vent (``"conventional"``).

The first fallback matters: measured on the baseline, falling back to the
conventional schedule after output switching has added gas at 35-40 ms
gives HIC36 690 (conventional airbag: 585), since the bag then holds more
gas than the conventional one and vents it through the smaller vent;
going on with the estimate keeps the controlled loop's benefit
(docs/faults.md). The thresholds are set from the fault-free
runs of the baseline and the envelope's corners (docs/faults.md: the largest
fault-free residuals and their margin).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._compile import compiled
from .._validation import bounded, validate
from ..constants import GRAVITY_MPS2 as G

__all__ = [
    "ACTUATOR_CHECKS",
    "FALLBACKS",
    "FALLBACK_CONVENTIONAL",
    "FALLBACK_ESTIMATED",
    "FALLBACK_NONE",
    "MONITOR_REASONS",
    "MonitorParams",
    "monitor_state",
    "monitor_step",
]

MONITOR_REASONS = ("", "range", "jump", "stuck", "residual", "vent", "pressure")
"""What tripped the monitor, by code (0: nothing)."""

ACTUATOR_CHECKS = 5
"""Codes from here on are actuator checks (the conventional fallback); below, head sensor checks."""

FALLBACKS = ("", "estimated", "conventional")
"""Where a monitored loop ended: not fallen back, on the estimate, on the conventional schedule."""
FALLBACK_NONE, FALLBACK_ESTIMATED, FALLBACK_CONVENTIONAL = range(3)

# vector: [max accel, max jump per period, stuck periods, residual abs, residual share, persist periods,
#          vent abs, vent share, pressure]
# state:  [last reading, have last, stuck count, estimate at stuck start, residual count, vent count, pressure count]
_AMAX, _JUMP, _NSTUCK, _RABS, _RREL, _NPERSIST, _VABS, _VREL, _PINN = range(9)
_LAST, _HAVE, _STUCKN, _STUCKE, _RESN, _VENTN, _PRESN = range(7)
_ONE_G = G


@dataclass(frozen=True, kw_only=True)
class MonitorParams:
    """Thresholds of the monitor's checks (module docstring).

    Attributes
    ----------
    max_accel_mps2 : float
        Largest plausible head acceleration [m/s^2].
    max_jerk_mps3 : float
        Largest plausible change of the head sensor per second [m/s^3].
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
def monitor_state() -> np.ndarray:
    """A fresh monitor state."""
    return np.zeros(7)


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
    the loop feeds back the estimate.
    """
    code = 0
    if sensor and abs(reading) > m[_AMAX]:
        code = 1
    if sensor and s[_HAVE] != 0.0:
        change = abs(reading - s[_LAST])
        if change > m[_JUMP]:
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
    s[_HAVE] = 1.0
    gap = sensor and abs(reading - estimate) > m[_RABS] + m[_RREL] * abs(estimate)
    if _persist(s, _RESN, gap, m[_NPERSIST]) and code == 0:
        code = 4
    vgap = abs(vent_position - vent_expected) > m[_VABS] + m[_VREL] * abs(vent_expected)
    if _persist(s, _VENTN, vgap, m[_NPERSIST]):
        code = 5
    if _persist(s, _PRESN, abs(pressure_gap) > m[_PINN], m[_NPERSIST]):
        code = 6  # the car's signals disagree with the estimator: an actuator, whatever the head sensor says
    return code
