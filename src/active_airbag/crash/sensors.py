"""The signals a car has, their noise, and the faults that can strike a sensor or an actuator.

The thesis feeds back the occupant's head acceleration, which no car can
measure. A car has the airbag control unit's accelerometer (the vehicle's
acceleration), a pressure sensor in the bag (or in the inflator's
chamber), the belt retractor's payout (its spool rotation) and a belt
tension sensor, the seat track position and an occupant class (a weight
sensor). :class:`SensorParams` gives their noise, and the process noise of
the estimator that turns them into an estimate of the head's deceleration
(:mod:`active_airbag.estimation`); :class:`FaultParams` injects one fault
into a controlled run (scenario ``[fault]``), applied by the loop's period
(:mod:`active_airbag.loop.period`), compiled or stepped.

Fault kinds (``magnitude`` in SI; the campaign's edge units in brackets):

=================== ==========================================================
``sensor_bias``      the head sensor reads a + m [m/s^2]
``sensor_drift``     a + m (t - t_0) [m/s^3]
``sensor_gain``      (1 + m) a [-]
``sensor_noise``     a + white noise of std m [m/s^2] (seeded)
``sensor_dropout``   0 for m seconds from t_0 [s]
``sensor_stuck``     the value at t_0 for m seconds [s]
``sensor_saturation`` a clipped to +-m [m/s^2]
``vent_slow``        the vent valve m times slower (bandwidth and rate) [-]
``vent_stuck_open``  the vent jammed at m times the original area [-]
``vent_stuck_closed`` the vent jammed at m times the original area, m < 1 [-]
``inflator_late``    the controlled inflator's flow m seconds late [s]
``inflator_weak``    the controlled inflator's flow times (1 - m) [-]
=================== ==========================================================

Faults strike the active system (the head sensor, the variable vent, the
controllable inflator) from the onset t_0 on; the conventional airbag's
pyrotechnic schedule before the control window is not touched.

The sensor noise defaults are stated assumptions of automotive parts, not a
data sheet: a bag pressure sensor of 0.25 % of a 200 kPa range (500 Pa), a
belt tension sensor of 50 N, a spool encoder of 0.5 mm of webbing, and the
control unit's accelerometer of 0.2 g.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._compile import compiled
from .._validation import bounded, validate

__all__ = [
    "FAULT_KINDS",
    "FAULT_STATE_SIZE",
    "FaultParams",
    "SensorParams",
    "actuator_fault",
    "fault_vector",
    "sensor_fault",
]

FAULT_KINDS = (
    "none",
    "sensor_bias",
    "sensor_drift",
    "sensor_gain",
    "sensor_noise",
    "sensor_dropout",
    "sensor_stuck",
    "sensor_saturation",
    "vent_slow",
    "vent_stuck_open",
    "vent_stuck_closed",
    "inflator_late",
    "inflator_weak",
)
"""Fault kinds, in the order of their codes in the compiled loop (module docstring)."""

_MAGNITUDE_RANGE = {
    "sensor_bias": (-2000.0, 2000.0),
    "sensor_drift": (-1.0e5, 1.0e5),
    "sensor_gain": (-1.0, 10.0),
    "sensor_noise": (0.0, 2000.0),
    "sensor_dropout": (0.0, 1.0),
    "sensor_stuck": (0.0, 1.0),
    "sensor_saturation": (0.0, 2000.0),
    "vent_slow": (1.0, 1000.0),
    "vent_stuck_open": (1.0, 100.0),
    "vent_stuck_closed": (0.0, 1.0),
    "inflator_late": (0.0, 0.05),
    "inflator_weak": (0.0, 1.0),
}
"""Allowed magnitude of each kind (SI, module docstring)."""

FAULT_MAGNITUDE_UNITS = {
    "none": "1",
    "sensor_bias": "m/s^2",
    "sensor_drift": "m/s^3",
    "sensor_gain": "1",
    "sensor_noise": "m/s^2",
    "sensor_dropout": "s",
    "sensor_stuck": "s",
    "sensor_saturation": "m/s^2",
    "vent_slow": "1",
    "vent_stuck_open": "1",
    "vent_stuck_closed": "1",
    "inflator_late": "s",
    "inflator_weak": "1",
}
"""The unit of each kind's magnitude (module docstring)."""


@dataclass(frozen=True, kw_only=True)
class SensorParams:
    """Noise of the car's signals and the estimator's process noise (module docstring).

    Attributes
    ----------
    pressure_noise_pa, belt_force_noise_n, payout_noise_m, vehicle_noise_mps2 : float
        Standard deviations of white noise on the bag pressure [Pa], the
        shoulder belt force [N], the belt payout [m] and the vehicle
        acceleration [m/s^2] (assumptions, module docstring).
    occupant_process_mps2 : float
        Estimator: unmodelled acceleration of the occupant's bodies and the
        bag panel [m/s^2] (its process noise; a tuning value).
    gas_process_kg_per_s : float
        Estimator: unmodelled gas flow [kg/s] (its process noise; a tuning value).
    seed : int
        Seed of the sensors' noise (the head sensor's is the simulation's).
    """

    pressure_noise_pa: float = bounded(500.0, doc="bag pressure sensor noise std [Pa] (assumption)")
    belt_force_noise_n: float = bounded(50.0, doc="belt tension sensor noise std [N] (assumption)")
    payout_noise_m: float = bounded(5.0e-4, doc="belt payout encoder noise std [m] (assumption)")
    vehicle_noise_mps2: float = bounded(2.0, doc="control unit accelerometer noise std [m/s^2] (assumption)")
    occupant_process_mps2: float = bounded(20.0, low=0.0, low_open=True, doc="estimator process noise [m/s^2]")
    gas_process_kg_per_s: float = bounded(0.05, low=0.0, low_open=True, doc="estimator gas process noise [kg/s]")
    seed: int = 1

    def __post_init__(self) -> None:
        extra: list[tuple[str, object, str]] = []
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            extra.append(("seed", self.seed, "a non-negative integer"))
        validate(self, "sensors", extra)

    def noise(self, n: int) -> np.ndarray:
        """White noise of the four signals at ``n`` instants, shape (n, 4): pressure, belt force, payout, vehicle."""
        std = np.array([self.pressure_noise_pa, self.belt_force_noise_n, self.payout_noise_m, self.vehicle_noise_mps2])
        return np.random.default_rng(self.seed).standard_normal((n, 4)) * std


@dataclass(frozen=True, kw_only=True)
class FaultParams:
    """One fault of the active system (module docstring); ``kind = "none"`` for none.

    Attributes
    ----------
    kind : str
        One of :data:`FAULT_KINDS`.
    magnitude : float
        Its size, SI (module docstring's table).
    onset_s : float
        When it strikes [s].
    seed : int
        Seed of a ``sensor_noise`` fault's noise.
    """

    kind: str = "none"
    magnitude: float = bounded(0.0, low=None, doc="the fault's size (SI; see the kinds)")
    onset_s: float = bounded(0.04, doc="onset of the fault [s]")
    seed: int = 7

    def __post_init__(self) -> None:
        extra: list[tuple[str, object, str]] = []
        if self.kind not in FAULT_KINDS:
            extra.append(("kind", self.kind, "one of " + ", ".join(FAULT_KINDS)))
        elif self.kind != "none":
            low, high = _MAGNITUDE_RANGE[self.kind]
            m = self.magnitude
            if isinstance(m, (int, float)) and not isinstance(m, bool) and math.isfinite(m) and not low <= m <= high:
                extra.append(("magnitude", m, f"[{low:g}, {high:g}] for {self.kind}"))
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            extra.append(("seed", self.seed, "a non-negative integer"))
        validate(self, "fault", extra)

    @property
    def code(self) -> int:
        """The kind's code in the compiled loop (its index in :data:`FAULT_KINDS`)."""
        return FAULT_KINDS.index(self.kind)

    def check_onset(self, end_s: float) -> None:
        """Raise if the onset is not inside a run that ends at ``end_s``."""
        from ..errors import ParameterError

        if self.kind != "none" and not self.onset_s < end_s:
            raise ParameterError(f"fault.onset_s = {self.onset_s!r}: must be inside the crash, [0, {end_s!r}) s")

    def noise(self, n: int) -> np.ndarray:
        """A ``sensor_noise`` fault's noise at ``n`` instants [m/s^2] (zeros for the other kinds)."""
        if self.kind != "sensor_noise":
            return np.zeros(n)
        return self.magnitude * np.random.default_rng(self.seed).standard_normal(n)


FAULT_STATE_SIZE = 8 + 1 + round(0.05 / 1.0e-4)
"""Length of a fault's state: held values, the slow vent's state and the late inflator's delay line."""

# fault vector: [code, magnitude, onset, original vent area, slow vent alpha, slow vent rate per period, delay periods]
# fault state:  [stuck value, stuck set, slow vent, slow started, delay position, (unused) x3, delay line ...]
_CODE, _MAG, _ONSET, _VREF, _SALPHA, _SRATE, _DELAY = range(7)
_HELD, _HELD_SET, _SLOW, _SLOW_SET, _POS, _LINE = 0, 1, 2, 3, 4, 8
(
    _NONE,
    _BIAS,
    _DRIFT,
    _GAIN,
    _NOISE,
    _DROPOUT,
    _STUCK,
    _SATURATION,
    _VENT_SLOW,
    _VENT_OPEN,
    _VENT_CLOSED,
    _INFL_LATE,
    _INFL_WEAK,
) = range(len(FAULT_KINDS))


def fault_vector(
    fault: FaultParams, *, vent_area_m2: float, bandwidth_hz: float, rate_m2_per_s: float, dt_s: float
) -> np.ndarray:
    """``fault`` as numbers for :func:`sensor_fault` / :func:`actuator_fault` at control period ``dt_s``.

    Parameters
    ----------
    fault : FaultParams
        The fault (kind, magnitude in SI, onset).
    vent_area_m2 : float
        The original vent area, the stuck vents' unit [m^2].
    bandwidth_hz, rate_m2_per_s : float
        The vent valve's bandwidth [Hz] and rate limit [m^2/s], which a
        ``vent_slow`` fault divides by its magnitude.
    dt_s : float
        Control period [s].

    Returns
    -------
    ndarray, shape (7,)
        Code, magnitude, onset [s], vent reference [m^2], the slow vent's
        per-period filter factor and rate step [m^2], the late inflator's delay [periods].
    """
    slow = max(fault.magnitude, 1.0)
    delay = round(fault.magnitude / dt_s) if fault.kind == "inflator_late" else 0
    return np.array(
        [
            float(fault.code),
            fault.magnitude,
            fault.onset_s,
            vent_area_m2,
            1.0 - math.exp(-2.0 * math.pi * bandwidth_hz / slow * dt_s),
            rate_m2_per_s / slow * dt_s,
            float(min(delay, FAULT_STATE_SIZE - _LINE - 1)),
        ]
    )


@compiled()
def sensor_fault(f: np.ndarray, s: np.ndarray, t: float, value: float, noise: float) -> float:
    """What the faulty head sensor reads at ``t`` when the truth is ``value``.

    Parameters
    ----------
    f : ndarray
        The fault (:func:`fault_vector`).
    s : ndarray, shape (FAULT_STATE_SIZE,)
        The fault's state (a stuck sensor's held value), updated in place.
    t : float
        Time [s].
    value : float
        The true head acceleration [m/s^2].
    noise : float
        The fault's own noise sample for a ``sensor_noise`` fault [m/s^2].

    Returns
    -------
    float
        The reading [m/s^2]: the truth before the onset or without a sensor fault.
    """
    code = int(f[_CODE])
    if code == _NONE or code > _SATURATION or t < f[_ONSET]:
        return value
    m = f[_MAG]
    if code == _BIAS:
        return value + m
    if code == _DRIFT:
        return value + m * (t - f[_ONSET])
    if code == _GAIN:
        return (1.0 + m) * value
    if code == _NOISE:
        return value + noise
    if code == _DROPOUT:
        return 0.0 if t < f[_ONSET] + m else value
    if code == _STUCK:
        if s[_HELD_SET] == 0.0:
            s[_HELD_SET] = 1.0
            s[_HELD] = value
        return s[_HELD] if t < f[_ONSET] + m else value
    return min(max(value, -m), m)


@compiled()
def actuator_fault(f: np.ndarray, s: np.ndarray, t: float, phi: float, vent: float) -> tuple[float, float]:
    """The inputs that reach the bag at ``t`` when the actuators deliver ``phi``/``vent`` (a fault changes them).

    Parameters
    ----------
    f : ndarray
        The fault (:func:`fault_vector`).
    s : ndarray, shape (FAULT_STATE_SIZE,)
        The fault's state (the slow vent's position, the late inflator's delay line), updated in place.
    t : float
        Time [s].
    phi, vent : float
        Inflator mass flow [kg/s] and vent area [m^2] the actuators deliver.

    Returns
    -------
    (float, float)
        Mass flow [kg/s] and vent area [m^2] that reach the bag.
    """
    code = int(f[_CODE])
    if code < _VENT_SLOW or t < f[_ONSET]:
        return phi, vent
    if code == _VENT_SLOW:
        if s[_SLOW_SET] == 0.0:
            s[_SLOW_SET] = 1.0
            s[_SLOW] = vent
        step = min(max(f[_SALPHA] * (vent - s[_SLOW]), -f[_SRATE]), f[_SRATE])
        s[_SLOW] = max(s[_SLOW] + step, 0.0)
        return phi, s[_SLOW]
    if code == _VENT_OPEN or code == _VENT_CLOSED:
        return phi, f[_MAG] * f[_VREF]
    if code == _INFL_WEAK:
        return (1.0 - f[_MAG]) * phi, vent
    n = int(f[_DELAY])  # inflator late: a delay line from the onset (zero flow until it fills)
    if n == 0:
        return phi, vent
    pos = int(s[_POS])
    late = s[_LINE + pos]
    s[_LINE + pos] = phi
    s[_POS] = float((pos + 1) % n)
    return late, vent
