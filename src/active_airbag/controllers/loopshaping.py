"""Loop-shaping controllers and their margins (thesis sections 3.2-3.3).

The thesis's structure, a PI controller with a second-order low-pass,

    C(s) = k (s + 2 pi f_i) / s * w^2 / (s^2 + 2 beta w s + w^2),  w = 2 pi f_lpf,

is judged on every operating-point model P_j by the open loop L = C P_j:
stability from the closed loop's poles; the phase margin at every 0 dB
crossing of |L| (the smallest counts); the gain margins from every crossing of
the negative real axis, L(jw) = -a (the loop k L goes unstable at k = 1/a): the
increase margin, the smallest such k above 1, and the reduction margin, the
largest below 1 (a loop with one is conditionally stable: less gain, from a
saturated or clipped actuator, can make it unstable); the peak of the
sensitivity S = 1 / (1 + L) and the largest |S| below 30 Hz (about 6 %
tracking error for a reference below 30 Hz at -24.5 dB). The crossings are
found on a dense frequency grid (:func:`grid_margins`), the same for the tuner
and for the reported margins; the tests check them against python-control's
``stability_margins`` and the closed-loop poles of k L.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import control
import numpy as np
from numpy.typing import NDArray

from .._validation import bounded, validate

__all__ = [
    "FREQUENCIES_HZ",
    "MARGIN_FREQUENCIES_HZ",
    "DesignCriteria",
    "GridMargins",
    "LoopMargins",
    "LoopShapingController",
    "bandwidth_hz",
    "grid_margins",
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
        The increase margin: the smallest gain factor above 1 at which the
        closed loop goes unstable (inf if none).
    phase_margin_deg : float
        Smallest phase margin over all 0 dB crossings of |L| [deg] (inf if none).
    sensitivity_peak_db : float
        max |S| [dB].
    s_max_below_low_db : float
        max |S| below the low-frequency limit (30 Hz) [dB].
    crossings_hz : tuple of float
        Every 0 dB crossing of |L| [Hz].
    above_one_at_top : bool
        Whether |L| > 1 at the grid's highest frequency (a loop without a
        crossing then has |L| > 1 throughout).
    gain_reduction_margin : float
        The largest gain factor below 1 at which the closed loop goes
        unstable (0 if none: the loop is not conditionally stable).
    """

    stable: bool
    gain_margin: float
    phase_margin_deg: float
    sensitivity_peak_db: float
    s_max_below_low_db: float
    crossings_hz: tuple[float, ...]
    above_one_at_top: bool = False
    gain_reduction_margin: float = 0.0

    @property
    def conditionally_stable(self) -> bool:
        """Whether less gain (by :attr:`gain_reduction_margin`) would make the stable loop unstable."""
        return self.stable and self.gain_reduction_margin > 0.0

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
        if self.gain_reduction_margin > 1.0 / criteria.min_gain_margin:
            out.append(
                f"conditionally stable: unstable at gain x{self.gain_reduction_margin:.3g} "
                f"(> 1/{criteria.min_gain_margin:g})"
            )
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


def _gain_crossing_points(log_mag: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Where log|L| passes 0: the grid interval's first index and the fraction of the way across it."""
    up = log_mag >= 0.0
    i = np.nonzero(up[:-1] != up[1:])[0]
    return i, -log_mag[i] / (log_mag[i + 1] - log_mag[i])


def _crossings(f: NDArray[np.float64], mag: NDArray[np.float64]) -> tuple[float, ...]:
    """Every 0 dB crossing of ``mag`` on the grid ``f`` (log-linear interpolation) [Hz]."""
    i, t = _gain_crossing_points(np.log(mag))
    log_f = np.log(f)
    return tuple(float(x) for x in np.exp(log_f[i] + t * (log_f[i + 1] - log_f[i])))


MARGIN_FREQUENCIES_HZ = np.logspace(np.log10(0.01), np.log10(4000.0), 6000)
"""Frequency grid of the reported margins [Hz]: from 0.01 Hz, so that a slow loop's crossing is not missed."""


def _grid(criteria: DesignCriteria, top_hz: float) -> NDArray[np.float64]:
    """The margins' frequency grid up to ``top_hz``, with the low-frequency limit itself on it."""
    f = MARGIN_FREQUENCIES_HZ[MARGIN_FREQUENCIES_HZ < top_hz]
    return np.unique(np.concatenate((f, [criteria.low_frequency_hz])))


@dataclass(frozen=True)
class GridMargins:
    """The crossings of one loop response on a frequency grid (:func:`grid_margins`).

    Attributes
    ----------
    crossings_hz : tuple of float
        Every 0 dB crossing of |L| [Hz].
    phase_margins_deg : tuple of float
        180 deg less |phase of L| at each of them [deg].
    critical_gains : tuple of float
        k = 1/a at every crossing L(jw) = -a of the negative real axis: the
        gain factors at which the closed loop k L has a pole on the
        imaginary axis (the unit circle).
    """

    crossings_hz: tuple[float, ...]
    phase_margins_deg: tuple[float, ...]
    critical_gains: tuple[float, ...]

    @property
    def phase_margin_deg(self) -> float:
        """The smallest phase margin (inf without a crossing) [deg]."""
        return min(self.phase_margins_deg, default=math.inf)

    @property
    def gain_margin(self) -> float:
        """The increase margin: the smallest critical gain above 1 (inf if none)."""
        return min((k for k in self.critical_gains if k > 1.0), default=math.inf)

    @property
    def gain_reduction_margin(self) -> float:
        """The reduction margin: the largest critical gain below 1 (0 if none)."""
        return max((k for k in self.critical_gains if k < 1.0), default=0.0)


def grid_margins(
    frequencies_hz: NDArray[np.float64],
    response: NDArray[np.complex128],
    *,
    exact: Callable[[float], complex] | None = None,
    end_values: Sequence[complex] = (),
) -> GridMargins:
    """Gain crossings with their phase margins, and critical gains, of a loop response L on a grid.

    A 0 dB crossing is where |L| passes 1 between two grid points; a crossing
    of the negative real axis is where Im L changes sign with Re L < 0 at
    both points, so that a tangency (the phase touching -180 deg without
    passing it) is not one. Between the two points the crossing is found by
    interpolation (log-linear for |L|, linear for L), or, with ``exact``, by
    Brent's method on the loop itself. The grid must be fine enough that L
    turns by well under 180 deg from one point to the next.

    Parameters
    ----------
    frequencies_hz : ndarray
        Increasing frequencies [Hz].
    response : ndarray of complex
        L(j 2 pi f) on them.
    exact : callable(f_hz) -> complex, optional
        The loop's response at any frequency, to refine each crossing.
    end_values : sequence of complex, optional
        L where it is real by construction (at 0 Hz, and at the Nyquist
        frequency of a discrete loop): each that is negative is a crossing.

    Returns
    -------
    GridMargins
    """
    from scipy.optimize import brentq

    f = np.asarray(frequencies_hz, dtype=float)
    h = np.asarray(response, dtype=complex)
    log_mag = np.log(np.abs(h))
    gi, t = _gain_crossing_points(log_mag)
    log_f = np.log(f)
    crossings = np.exp(log_f[gi] + t * (log_f[gi + 1] - log_f[gi]))
    at = h[gi] + t * (h[gi + 1] - h[gi])
    below = np.signbit(h.imag)
    pi = np.nonzero((below[:-1] != below[1:]) & (h.real[:-1] < 0.0) & (h.real[1:] < 0.0))[0]
    tp = h.imag[pi] / (h.imag[pi] - h.imag[pi + 1])
    critical = np.exp(-(log_mag[pi] + tp * (log_mag[pi + 1] - log_mag[pi])))
    if exact is not None:
        for n, i in enumerate(gi):
            crossings[n] = brentq(lambda x: math.log(abs(exact(x))), f[i], f[i + 1], xtol=1e-12, rtol=1e-13)
            at[n] = exact(float(crossings[n]))
        for n, i in enumerate(pi):
            x = brentq(lambda x: exact(x).imag, f[i], f[i + 1], xtol=1e-12, rtol=1e-13)
            critical[n] = 1.0 / abs(exact(x))
    ends = [1.0 / abs(v) for v in end_values if np.isfinite(v) and v.real < 0.0 and abs(v.imag) <= 1e-9 * abs(v)]
    return GridMargins(
        crossings_hz=tuple(float(x) for x in crossings),
        phase_margins_deg=tuple(float(x) for x in 180.0 - np.abs(np.degrees(np.angle(at)))),
        critical_gains=tuple(float(x) for x in critical) + tuple(ends),
    )


def _real_end_values(loop: control.LTI) -> list[complex]:
    """L at 0 Hz and, for a discrete loop, at its Nyquist frequency (where L is real), unless a pole lies there.

    An integrator's pole at s = 0 (z = 1) makes |L| unbounded there, not a
    crossing; evaluated, it gives a huge finite value for a sampled loop
    (rounding), which would read as a critical gain of about 1e-13.
    """
    points = [0.0 if loop.isctime() else 1.0] + ([] if loop.isctime() else [-1.0])
    poles = np.atleast_1d(control.poles(loop))
    out = []
    with warnings.catch_warnings():  # python-control divides by zero at a pole
        warnings.simplefilter("ignore", RuntimeWarning)
        for p in points:
            if poles.size and np.min(np.abs(poles - p)) < 1e-6:
                continue
            v = complex(np.squeeze(loop(p)))
            if np.isfinite(v):
                out.append(v)
    return out


def _margins(
    loop: control.LTI, criteria: DesignCriteria, frequencies_hz: NDArray[np.float64], *, stable: bool
) -> LoopMargins:
    lj = np.squeeze(control.frequency_response(loop, 2 * np.pi * frequencies_hz).complex)

    def exact(f_hz: float) -> complex:
        return complex(np.squeeze(control.frequency_response(loop, [2 * math.pi * f_hz]).complex))

    grid = grid_margins(frequencies_hz, lj, exact=exact, end_values=_real_end_values(loop))
    s_db = 20 * np.log10(np.abs(1.0 / (1.0 + lj)))
    low = frequencies_hz <= criteria.low_frequency_hz
    return LoopMargins(
        stable=stable,
        gain_margin=grid.gain_margin,
        phase_margin_deg=grid.phase_margin_deg,
        sensitivity_peak_db=float(np.max(s_db)),
        s_max_below_low_db=float(np.max(s_db[low])),
        crossings_hz=grid.crossings_hz,
        above_one_at_top=bool(np.abs(lj[-1]) > 1.0),
        gain_reduction_margin=grid.gain_reduction_margin,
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
