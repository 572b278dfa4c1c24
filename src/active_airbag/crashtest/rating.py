"""Objective rating of a simulated signal against a test's (ISO/TS 18571:2014, "Road vehicles - Objective rating
metric for non-ambiguous signals").

Both signals are resampled at 10 kHz on the interval they share (or a given
one). With T the test (reference) and C the simulation (comparison), N
samples:

* **corridor** Z: inner and outer corridors of half widths ``a0 max|T|`` and
  ``b0 max|T|`` around T; a sample scores 1 inside the inner, 0 outside
  the outer and ``((b0 max|T| - |C - T|) / ((b0 - a0) max|T|))^kz`` between;
  Z is the mean;
* **phase** E_P: C is shifted against T by up to ``max_shift N`` samples
  (left shifts tried first, the smallest shift kept on ties) to the largest
  Pearson correlation over the overlap; n samples of shift score
  ``((max_shift N - n) / (max_shift N))^kp`` (1 at no shift, 0 at the limit);
* **magnitude** E_M: the shifted, overlapping curves are aligned by dynamic
  time warping (squared differences, steps (1,0), (0,1), (1,1), a
  Sakoe-Chiba band of ``dtw_window`` of the length); the relative L1 error of
  the warped curves e_M scores ``((eps_m - e_M) / eps_m)^km``, 0 past eps_m;
* **slope** E_S: the derivatives of the shifted curves (central differences,
  smoothed by a 9-point moving average, shorter centred ones at the ends)
  give the relative L1 error e_S, scoring ``((eps_s - e_S) / eps_s)^ks``;
* **overall** R = 0.4 Z + 0.2 E_P + 0.2 E_M + 0.2 E_S, graded excellent
  (R > 0.94), good (> 0.80), fair (> 0.58) or poor.

The parameters are ISO/TS 18571's (:class:`RatingParameters`). A signal
rated against itself scores 1.0 on every part.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._compile import compile_for, compiled
from .._json import finite_or_none
from .._validation import bounded, validate
from ..errors import InputFileError, Problem

__all__ = ["GRADES", "Rating", "RatingParameters", "dtw_align", "iso18571_rating"]

FloatArray = NDArray[np.float64]

GRADES = ((0.94, "excellent"), (0.80, "good"), (0.58, "fair"), (-math.inf, "poor"))
"""Lower bounds (exclusive) of the overall rating's grades, best first."""


@dataclass(frozen=True, kw_only=True)
class RatingParameters:
    """The parameters of the ISO/TS 18571 metric (the standard's values by default).

    Attributes
    ----------
    sample_rate_hz : float
        Both signals are resampled at this rate [Hz] (10 kHz).
    a0, b0 : float
        Inner and outer corridor half widths, fractions of max|T| (0.05, 0.5).
    kz : float
        Exponent of the corridor score between the corridors (2).
    max_shift : float
        Largest phase shift, a fraction of the interval (0.2).
    kp, km, ks : float
        Exponents of the phase, magnitude and slope scores (1).
    eps_m, eps_s : float
        Relative errors at which the magnitude and slope scores reach 0 (0.5, 2.0).
    dtw_window : float
        Sakoe-Chiba band of the time warping, a fraction of the length (0.1).
    weights : tuple of float
        Weights of corridor, phase, magnitude and slope (0.4, 0.2, 0.2, 0.2).
    """

    sample_rate_hz: float = bounded(10_000.0, low=100.0, high=1e6)
    a0: float = bounded(0.05, low=0.0, high=1.0, low_open=True, high_open=True)
    b0: float = bounded(0.5, low=0.0, high=10.0, low_open=True)
    kz: float = bounded(2.0, low=0.0, high=10.0, low_open=True)
    max_shift: float = bounded(0.2, low=0.0, high=0.5, low_open=True)
    kp: float = bounded(1.0, low=0.0, high=10.0, low_open=True)
    km: float = bounded(1.0, low=0.0, high=10.0, low_open=True)
    ks: float = bounded(1.0, low=0.0, high=10.0, low_open=True)
    eps_m: float = bounded(0.5, low=0.0, high=10.0, low_open=True)
    eps_s: float = bounded(2.0, low=0.0, high=10.0, low_open=True)
    dtw_window: float = bounded(0.1, low=0.0, high=1.0, low_open=True)
    weights: tuple[float, float, float, float] = (0.4, 0.2, 0.2, 0.2)

    def __post_init__(self) -> None:
        extra: list[Problem] = []
        if self.b0 <= self.a0:
            extra.append(("b0", self.b0, f"a number above a0 = {self.a0:g}"))
        if len(self.weights) != 4 or min(self.weights) < 0 or abs(sum(self.weights) - 1.0) > 1e-9:
            extra.append(("weights", self.weights, "four numbers >= 0 that sum to 1"))
        validate(self, "rating", extra)


@dataclass(frozen=True)
class Rating:
    """An ISO/TS 18571 rating of a comparison signal against a reference.

    Attributes
    ----------
    corridor, phase, magnitude, slope : float
        The four scores, each in [0, 1].
    overall : float
        Their weighted sum.
    grade : str
        ``excellent``, ``good``, ``fair`` or ``poor``.
    shift_s : float
        The phase shift found [s]; positive when the comparison lags.
    start_s, end_s : float
        The interval rated [s].
    correlation : float
        Pearson correlation of the shifted curves.
    magnitude_error, slope_error : float
        The relative errors behind the magnitude and slope scores.
    """

    corridor: float
    phase: float
    magnitude: float
    slope: float
    overall: float
    grade: str
    shift_s: float
    start_s: float
    end_s: float
    correlation: float
    magnitude_error: float
    slope_error: float

    def to_json(self) -> dict[str, float | str | None]:
        """The rating as JSON-ready numbers (times in ms; an infinite error as None)."""
        return {
            "corridor": finite_or_none(self.corridor),
            "phase": finite_or_none(self.phase),
            "magnitude": finite_or_none(self.magnitude),
            "slope": finite_or_none(self.slope),
            "overall": finite_or_none(self.overall),
            "grade": self.grade,
            "shift_ms": finite_or_none(self.shift_s * 1e3),
            "start_ms": finite_or_none(self.start_s * 1e3),
            "end_ms": finite_or_none(self.end_s * 1e3),
            "correlation": finite_or_none(self.correlation),
            "magnitude_error": finite_or_none(self.magnitude_error),
            "slope_error": finite_or_none(self.slope_error),
        }


def _score(error: float, limit: float, exponent: float) -> float:
    return 0.0 if error >= limit else ((limit - error) / limit) ** exponent


def _correlation(a: FloatArray, b: FloatArray) -> float:
    sa, sb = float(np.std(a)), float(np.std(b))
    if sa == 0.0 or sb == 0.0:
        return 1.0 if sa == sb and np.array_equal(a - a.mean(), b - b.mean()) else 0.0
    return float(np.mean((a - a.mean()) * (b - b.mean())) / (sa * sb))


def _phase_shift(t: FloatArray, c: FloatArray, limit: int) -> tuple[int, float]:
    """The shift (samples; positive: c lags t) of largest correlation within ``limit``, smallest on ties."""
    best, best_rho = 0, _correlation(t, c)
    for m in range(1, limit):
        for shift in (m, -m):  # c moved left (earlier) first
            rho = _correlation(t[:-m], c[m:]) if shift > 0 else _correlation(t[m:], c[:-m])
            if rho > best_rho:
                best, best_rho = shift, rho
    return best, best_rho


def _overlap(t: FloatArray, c: FloatArray, shift: int) -> tuple[FloatArray, FloatArray]:
    if shift > 0:
        return t[:-shift], c[shift:]
    if shift < 0:
        return t[-shift:], c[:shift]
    return t, c


@compiled()
def _dtw_path(x: FloatArray, y: FloatArray, band: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    n, m = x.size, y.size
    width = 2 * band + 1
    cost = np.full((n, width), np.inf)  # cost[i, j - i + band]
    for i in range(n):
        for k in range(width):
            j = i + k - band
            if j < 0 or j >= m:
                continue
            d = (x[i] - y[j]) ** 2
            if i == 0 and j == 0:
                cost[i, k] = d
                continue
            best = np.inf
            if i > 0 and k + 1 < width:
                best = min(best, cost[i - 1, k + 1])  # (i - 1, j)
            if k > 0:
                best = min(best, cost[i, k - 1])  # (i, j - 1)
            if i > 0:
                best = min(best, cost[i - 1, k])  # (i - 1, j - 1)
            cost[i, k] = d + best
    ii = np.empty(n + m, dtype=np.int64)
    jj = np.empty(n + m, dtype=np.int64)
    i, j, p = n - 1, m - 1, 0
    while True:
        ii[p], jj[p] = i, j
        p += 1
        if i == 0 and j == 0:
            break
        k = j - i + band
        diag = cost[i - 1, k] if i > 0 and j > 0 else np.inf
        up = cost[i - 1, k + 1] if i > 0 and k + 1 < width else np.inf
        left = cost[i, k - 1] if j > 0 and k > 0 else np.inf
        if diag <= up and diag <= left:
            i, j = i - 1, j - 1
        elif up <= left:
            i -= 1
        else:
            j -= 1
    return ii[:p][::-1].copy(), jj[:p][::-1].copy()


def dtw_align(x: FloatArray, y: FloatArray, window: float) -> tuple[FloatArray, FloatArray]:
    """``x`` and ``y`` warped onto their optimal dynamic-time-warping path.

    Squared differences, steps (1, 0), (0, 1) and (1, 1) of weight 1, and a
    Sakoe-Chiba band of ``ceil(window n)`` samples (``n`` the longer length).

    Parameters
    ----------
    x, y : ndarray, shape (n,) and (m,)
        The two signals, sampled alike.
    window : float
        The band's half width as a fraction of the longer length [-]
        (widened to ``abs(n - m)`` so that a path exists).

    Returns
    -------
    (ndarray, ndarray)
        ``x`` and ``y`` at the path's index pairs (equal lengths).
    """
    x, y = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(y, dtype=float)
    band = max(math.ceil(window * max(x.size, y.size)), abs(x.size - y.size))
    compile_for(_dtw_path, (x, y, band))
    ii, jj = _dtw_path(x, y, band)
    return x[ii], y[jj]


def _smoothed_slope(y: FloatArray, dt: float) -> FloatArray:
    """Central-difference derivative, then a centred moving average of 9 (1, 3, 5, 7 at the ends)."""
    d = np.gradient(y, dt)
    n = d.size
    cumulative = np.concatenate(([0.0], np.cumsum(d)))
    half = np.minimum(np.minimum(np.arange(n), np.arange(n)[::-1]), 4)
    return (cumulative[np.arange(n) + half + 1] - cumulative[np.arange(n) - half]) / (2 * half + 1)


def _resample(time_s: FloatArray, values: FloatArray, grid: FloatArray, what: str) -> FloatArray:
    t, v = np.asarray(time_s, dtype=float), np.asarray(values, dtype=float)
    if t.size < 2 or np.any(np.diff(t) <= 0.0) or not np.all(np.isfinite(v)):
        raise InputFileError(f"{what}: needs finite values at strictly increasing times")
    return np.interp(grid, t, v)


def iso18571_rating(
    reference: tuple[FloatArray, FloatArray],
    comparison: tuple[FloatArray, FloatArray],
    *,
    start_s: float | None = None,
    end_s: float | None = None,
    parameters: RatingParameters | None = None,
) -> Rating:
    """Rate ``comparison`` (time [s], values) against ``reference`` (the test) by ISO/TS 18571 (module docstring).

    Parameters
    ----------
    reference, comparison : tuple of ndarray
        (time [s], values), any units as long as both share them.
    start_s, end_s : float, optional
        The interval rated [s]; the signals' common span by default.
    parameters : RatingParameters, optional

    Raises
    ------
    InputFileError
        A signal is not finite at increasing times, or the interval holds
        fewer than 20 samples at the rating's rate.
    """
    p = parameters or RatingParameters()
    if start_s is not None and end_s is not None and not start_s < end_s:
        raise InputFileError(f"rating interval: start {start_s * 1e3:g} ms must be before end {end_s * 1e3:g} ms")
    t0 = max(float(reference[0][0]), float(comparison[0][0]), -math.inf if start_s is None else start_s)
    t1 = min(float(reference[0][-1]), float(comparison[0][-1]), math.inf if end_s is None else end_s)
    dt = 1.0 / p.sample_rate_hz
    n = math.floor((t1 - t0) / dt + 1e-9) + 1 if t1 > t0 else 0
    if n < 20:
        raise InputFileError(
            f"rating interval {t0 * 1e3:.1f}..{t1 * 1e3:.1f} ms: the signals share too little time "
            f"(needs at least 20 samples at {p.sample_rate_hz:g} Hz)"
        )
    grid = np.asarray(t0 + dt * np.arange(n), dtype=float)
    ref = _resample(*reference, grid, "rating reference")
    cmp_ = _resample(*comparison, grid, "rating comparison")
    peak = float(np.max(np.abs(ref)))
    inner, outer = p.a0 * peak, p.b0 * peak
    diff = np.abs(cmp_ - ref)
    if peak == 0.0:
        corridor = 1.0 if np.all(diff == 0.0) else 0.0
    else:
        between = np.clip((outer - diff) / (outer - inner), 0.0, 1.0) ** p.kz
        corridor = float(np.mean(np.where(diff <= inner, 1.0, np.where(diff > outer, 0.0, between))))
    limit = p.max_shift * n
    shift, rho = _phase_shift(ref, cmp_, math.floor(limit) + 1)
    phase = 0.0 if abs(shift) >= limit else ((limit - abs(shift)) / limit) ** p.kp
    ref_s, cmp_s = _overlap(ref, cmp_, shift)
    cmp_w, ref_w = dtw_align(cmp_s, ref_s, p.dtw_window)
    norm = float(np.sum(np.abs(ref_w)))
    e_mag = float(np.sum(np.abs(cmp_w - ref_w))) / norm if norm > 0 else (0.0 if np.all(cmp_w == 0) else math.inf)
    d_ref, d_cmp = _smoothed_slope(ref_s, dt), _smoothed_slope(cmp_s, dt)
    slope_norm = float(np.sum(np.abs(d_ref)))
    diff_slope = float(np.sum(np.abs(d_cmp - d_ref)))
    e_slope = diff_slope / slope_norm if slope_norm > 0 else (0.0 if diff_slope == 0.0 else math.inf)
    magnitude = _score(e_mag, p.eps_m, p.km)
    slope = _score(e_slope, p.eps_s, p.ks)
    wz, wp, wm, ws = p.weights
    overall = wz * corridor + wp * phase + wm * magnitude + ws * slope
    grade = next(name for bound, name in GRADES if overall > bound)
    return Rating(
        corridor=corridor,
        phase=phase,
        magnitude=magnitude,
        slope=slope,
        overall=overall,
        grade=grade,
        shift_s=shift * dt,
        start_s=float(grid[0]),
        end_s=float(grid[-1]),
        correlation=rho,
        magnitude_error=e_mag,
        slope_error=e_slope,
    )
