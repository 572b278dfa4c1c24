"""Cumulative exceedance: the level a channel reaches or passes for a given total time.

Force-duration limits (the neck's shear and tension and the femur's force
in Euro NCAP's and UN R94's frontal assessments) and the head's 3 ms
criterion bound the level a channel reaches or exceeds for a *cumulative*
time d: the largest L with time{|y| >= L} >= d, summed over every interval
where it holds. On uniform samples each sample stands for one sample
interval dt, so the level of d > 0 is the ceil(d / dt)-th largest sample and
the level of 0 the peak. Against a linear interpolation of the same samples
(as crashmetrics computes it) the level differs by at most the largest
change between two neighbouring samples (checked in the tests).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ParameterError

__all__ = ["exceedance_levels"]


def exceedance_levels(signal: ArrayLike, dt_s: float, durations_s: ArrayLike) -> NDArray[np.float64]:
    """The level ``signal`` reaches or exceeds for each cumulative duration (module docstring).

    Parameters
    ----------
    signal : array_like, shape (n,)
        Uniformly sampled channel, already in the sense the limit bounds (tension positive, a shear's
        magnitude); any unit, kept.
    dt_s : float
        Sample interval [s], > 0.
    durations_s : array_like, shape (m,)
        Cumulative durations [s], >= 0; one longer than the record gives the record's smallest sample.

    Returns
    -------
    ndarray, shape (m,)
        The levels, non-increasing in the duration.
    """
    y = np.asarray(signal, dtype=float)
    d = np.asarray(durations_s, dtype=float)
    if y.ndim != 1 or y.size == 0 or not np.isfinite(y).all():
        raise ParameterError(f"signal of shape {y.shape}: must be 1-D, non-empty and finite")
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        raise ParameterError(f"dt_s = {dt_s!r}: must be a positive sample interval [s]")
    if d.ndim != 1 or not np.isfinite(d).all() or (d < 0.0).any():
        raise ParameterError("durations_s: must be a 1-D array of finite durations >= 0 [s]")
    ranked = np.sort(y)[::-1]
    # ceil(d/dt) samples cover d; the tolerance keeps 3 ms at 0.1 ms steps at 30 samples, not 31
    count = np.ceil(d / dt_s - 1e-9).astype(np.int64)
    return ranked[np.minimum(np.maximum(count - 1, 0), y.size - 1)]
