"""Loop-shaping controllers and their margins (thesis sections 3.2-3.3).

The thesis's structure, a PI controller with a second-order low-pass,

    C(s) = k (s + 2 pi f_i) / s * w^2 / (s^2 + 2 beta w s + w^2),  w = 2 pi f_lpf,

is judged on every operating-point model P_j by the open loop L = C P_j:
gain and phase margins (python-control's ``stability_margins`` with
``returnall=True``, taking the smallest over all crossings), the peak of the
sensitivity S = 1 / (1 + L), the largest |S| below 30 Hz (about 6 % tracking
error for a reference below 30 Hz at -24.5 dB), and every 0 dB crossing of |L|.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace

import control
import numpy as np
from numpy.typing import NDArray

from .._validation import bounded, validate

__all__ = [
    "FREQUENCIES_HZ",
    "DesignCriteria",
    "LoopMargins",
    "LoopShapingController",
    "bandwidth_hz",
    "loop_margins",
]

FREQUENCIES_HZ = np.logspace(np.log10(0.5), np.log10(4000.0), 2500)
"""Frequency grid of the sensitivity and crossing evaluations [Hz]."""


@dataclass(frozen=True, kw_only=True)
class LoopShapingController:
    """C(s) = k (s + 2 pi f_i)/s * w^2/(s^2 + 2 beta w s + w^2).

    Attributes
    ----------
    gain : float
        k; its sign makes the loop negative feedback (the sign of the plant).
    integrator_hz : float
        f_i, the PI zero [Hz].
    lowpass_hz : float
        f_lpf [Hz].
    lowpass_damping : float
        beta [-].
    """

    gain: float = bounded(low=None, doc="k, signed like the plant [input unit per m/s^2]")
    integrator_hz: float = bounded(low=0.0, low_open=True, doc="f_i [Hz]")
    lowpass_hz: float = bounded(1000.0, low=0.0, low_open=True, doc="f_lpf [Hz]")
    lowpass_damping: float = bounded(0.7, low=0.0, low_open=True, doc="beta [-]")

    def __post_init__(self) -> None:
        validate(self, "controller")

    @property
    def pi(self) -> control.TransferFunction:
        """k (s + 2 pi f_i) / s."""
        return control.tf([self.gain, self.gain * 2 * math.pi * self.integrator_hz], [1.0, 0.0])

    @property
    def lowpass(self) -> control.TransferFunction:
        """w^2 / (s^2 + 2 beta w s + w^2)."""
        w = 2 * math.pi * self.lowpass_hz
        return control.tf([w * w], [1.0, 2 * self.lowpass_damping * w, w * w])

    def transfer_function(self) -> control.TransferFunction:
        """C(s)."""
        return self.pi * self.lowpass

    def frequency_response(self, frequencies_hz: NDArray[np.float64]) -> NDArray[np.complex128]:
        """C(j 2 pi f), evaluated directly (the same as ``transfer_function()``'s, checked in the tests)."""
        s = 2j * np.pi * np.asarray(frequencies_hz, dtype=float)
        w = 2 * math.pi * self.lowpass_hz
        pi_part = self.gain * (s + 2 * math.pi * self.integrator_hz) / s
        return np.asarray(pi_part * w * w / (s * s + 2 * self.lowpass_damping * w * s + w * w), dtype=complex)

    def with_gain(self, gain: float) -> LoopShapingController:
        """The same structure with another gain."""
        return replace(self, gain=gain)


@dataclass(frozen=True)
class DesignCriteria:
    """The thesis's criteria for every operating-point model (section 3.2)."""

    min_gain_margin: float = bounded(2.0, low=1.0, doc="smallest gain margin [-]")
    min_phase_margin_deg: float = bounded(45.0, low=0.0, high=180.0, doc="smallest phase margin [deg]")
    max_sensitivity_db: float = bounded(6.0, low=0.0, doc="largest |S| [dB]")
    max_low_frequency_sensitivity_db: float = bounded(-24.5, low=None, high=0.0, doc="largest |S| below f_low [dB]")
    low_frequency_hz: float = bounded(30.0, low=0.0, low_open=True, doc="f_low [Hz]")

    def __post_init__(self) -> None:
        validate(self, "criteria")


@dataclass(frozen=True)
class LoopMargins:
    """Margins of one loop C P_j.

    Attributes
    ----------
    stable : bool
        Whether the closed loop is stable (poles of 1 + L in the left half plane).
    gain_margin : float
        Smallest gain margin over all phase crossings (inf if none).
    phase_margin_deg : float
        Smallest phase margin over all gain crossings [deg].
    sensitivity_peak_db : float
        max |S| [dB].
    s_max_below_low_db : float
        max |S| below the low-frequency limit (30 Hz) [dB].
    crossings_hz : tuple of float
        Every 0 dB crossing of |L| [Hz].
    above_one_at_top : bool
        Whether |L| > 1 at the grid's highest frequency (a loop without a
        crossing then has |L| > 1 throughout).
    """

    stable: bool
    gain_margin: float
    phase_margin_deg: float
    sensitivity_peak_db: float
    s_max_below_low_db: float
    crossings_hz: tuple[float, ...]
    above_one_at_top: bool = False

    @property
    def bandwidth_hz(self) -> float:
        """The loop's bandwidth (:func:`bandwidth_hz`) [Hz]."""
        return bandwidth_hz(self.crossings_hz, above_one_at_top=self.above_one_at_top)

    @property
    def crosses_over(self) -> bool:
        """Whether |L| crosses 1 on the grid (its bandwidth is finite and positive)."""
        return bool(self.crossings_hz)

    def unmet(self, criteria: DesignCriteria) -> list[str]:
        """Names of the criteria this loop misses."""
        out = []
        if not self.stable:
            out.append("closed loop unstable")
        if self.gain_margin < criteria.min_gain_margin:
            out.append(f"gain margin {self.gain_margin:.2f} < {criteria.min_gain_margin:g}")
        if self.phase_margin_deg < criteria.min_phase_margin_deg:
            out.append(f"phase margin {self.phase_margin_deg:.1f} deg < {criteria.min_phase_margin_deg:g}")
        if self.sensitivity_peak_db > criteria.max_sensitivity_db:
            out.append(f"|S| peak {self.sensitivity_peak_db:.1f} dB > {criteria.max_sensitivity_db:g}")
        if self.s_max_below_low_db > criteria.max_low_frequency_sensitivity_db:
            out.append(
                f"|S| below {criteria.low_frequency_hz:g} Hz {self.s_max_below_low_db:.1f} dB > "
                f"{criteria.max_low_frequency_sensitivity_db:g}"
            )
        return out


def bandwidth_hz(crossings_hz: tuple[float, ...], *, above_one_at_top: bool) -> float:
    """A loop's bandwidth: its highest 0 dB crossing [Hz].

    The one convention for every loop of the toolkit: a loop whose |L| never
    crosses 1 on the grid has bandwidth 0 where |L| < 1 throughout (it does
    nothing) and inf where |L| > 1 throughout (beyond the grid).

    Parameters
    ----------
    crossings_hz : tuple of float
        The 0 dB crossings of |L| on the grid [Hz].
    above_one_at_top : bool
        Whether |L| > 1 at the grid's highest frequency.

    Returns
    -------
    float
        The bandwidth [Hz].
    """
    if crossings_hz:
        return max(crossings_hz)
    return math.inf if above_one_at_top else 0.0


def _crossings(f: NDArray[np.float64], mag: NDArray[np.float64]) -> tuple[float, ...]:
    above = mag >= 1.0
    idx = np.nonzero(above[:-1] != above[1:])[0]
    out = []
    for i in idx:
        # log-linear interpolation of |L| = 1 between grid points
        l0, l1 = np.log(mag[i]), np.log(mag[i + 1])
        x0, x1 = np.log(f[i]), np.log(f[i + 1])
        out.append(float(np.exp(x0 + (0.0 - l0) * (x1 - x0) / (l1 - l0))))
    return tuple(out)


def _grid(criteria: DesignCriteria, top_hz: float) -> NDArray[np.float64]:
    """The frequency grid up to ``top_hz``, with the low-frequency limit itself on it."""
    f = FREQUENCIES_HZ[FREQUENCIES_HZ < top_hz]
    return np.unique(np.concatenate((f, [criteria.low_frequency_hz])))


def _is_phase_crossing(loop: control.LTI, w_rad_s: float) -> bool:
    """Whether ``loop``'s phase is -180 deg (within 10 deg) where :func:`control.stability_margins` reports a crossing.

    python-control 0.10 can report a phase crossing at 0 rad/s, with a gain
    margin of about zero, for a loop with an integrator (a pole at s = 0 or
    z = 1), whose phase there is -90 deg: a loop-shaping design's PI part.
    Such a crossing is not one. A crossing at 0 rad/s is judged just above it.
    """
    w = max(float(w_rad_s), 1.0e-6)
    h = complex(np.squeeze(control.frequency_response(loop, [w]).complex))
    return bool(abs(abs(math.degrees(math.atan2(h.imag, h.real))) - 180.0) <= 10.0)


def _margins(
    loop: control.LTI, criteria: DesignCriteria, frequencies_hz: NDArray[np.float64], *, stable: bool
) -> LoopMargins:
    with warnings.catch_warnings():
        # python-control's own choice of method for a high-order discrete loop; its answer is the one wanted
        warnings.filterwarnings("ignore", message="stability_margins: Falling back", category=UserWarning)
        gm, pm, _, w_phase, _, _ = control.stability_margins(loop, returnall=True)
    gms = np.atleast_1d(np.asarray(gm, dtype=float))
    at = np.atleast_1d(np.asarray(w_phase, dtype=float))
    pms = np.atleast_1d(np.asarray(pm, dtype=float))
    real = np.array([_is_phase_crossing(loop, w) for w in at], dtype=bool) if at.size == gms.size else True
    gms = gms[np.isfinite(gms) & (gms > 0) & real]
    pms = pms[np.isfinite(pms)]
    lj = np.squeeze(control.frequency_response(loop, 2 * np.pi * frequencies_hz).complex)
    s_db = 20 * np.log10(np.abs(1.0 / (1.0 + lj)))
    low = frequencies_hz <= criteria.low_frequency_hz
    return LoopMargins(
        stable=stable,
        gain_margin=float(np.min(gms)) if gms.size else math.inf,
        phase_margin_deg=float(np.min(pms)) if pms.size else math.inf,
        sensitivity_peak_db=float(np.max(s_db)),
        s_max_below_low_db=float(np.max(s_db[low])),
        crossings_hz=_crossings(frequencies_hz, np.abs(lj)),
        above_one_at_top=bool(np.abs(lj[-1]) > 1.0),
    )


def loop_margins(
    controller: control.TransferFunction | control.StateSpace,
    plant: control.StateSpace | control.TransferFunction,
    *,
    criteria: DesignCriteria | None = None,
) -> LoopMargins:
    """Margins of the loop ``controller * plant`` (continuous time); |S| at the low-frequency limit included.

    Parameters
    ----------
    controller : TransferFunction or StateSpace
        C(s).
    plant : StateSpace or TransferFunction
        P(s), continuous.
    criteria : DesignCriteria, optional
        Where the low-frequency limit lies; the thesis's criteria by default.

    Returns
    -------
    LoopMargins
        Stability (closed-loop poles), gain and phase margins, sensitivity
        peaks and every 0 dB crossing, on ``FREQUENCIES_HZ``.
    """
    crit = criteria or DesignCriteria()
    loop = control.series(plant, controller)
    stable = bool(np.all(np.real(control.poles(control.feedback(loop, 1))) < 0))
    return _margins(loop, crit, _grid(crit, math.inf), stable=stable)
