"""Compiled exact search for the HIC window (see :func:`active_airbag.injury.hic`).

Branch and bound over the windows (t_i, t_j). Each candidate is

    v(i, j) = A^2.5 / D^1.5,  A = C_j - C_i,  D = t_j - t_i,

with C the cumulative trapezoidal integral of |a| (in g). Since |a| >= 0, C
never decreases, and the trapezoidal mean A / D of a window never exceeds
its largest sample. So for the end samples j0 <= j <= j1 of one start i,

    v(i, j) <= min( A(i, j1)^2.5 / D(i, j0)^1.5,  A(i, j1) max(a_i..a_j1)^1.5 ),

the first bound tight for long windows, the second for short ones. The
search seeds the best value with the longest window from every start (the
answer whenever the window limit binds), then visits each start's ends in
blocks of ``BLOCK`` samples and evaluates only the blocks whose bound beats
the best found so far (a whole start is skipped on the bound of its longest
window). Every skipped pair is provably no better, so the result equals the
brute-force maximum over all sample pairs; the tests check that on random
signals. Range maxima come from a sparse table (O(1) per query). Bounds are
inflated by 1e-12 relative so that rounding in C never prunes a pair that
could tie.

The bounds are compared without square roots, on both sides squared: A^2.5 /
D^1.5 <= v* as A^5 <= v*^2 D^3 and A M^1.5 <= v* as A^2 M^3 <= v*^2 (all
terms positive; their rounding, a few units in the last place, is far inside
the 1e-12 slack). The same test screens each pair of a block before its value
is computed. Where a power leaves the normal range of doubles (below
``_TINY``) nothing is pruned, so the search stays exact there too, only slower.
"""

from __future__ import annotations

import math

import numpy as np

from .._compile import compiled

__all__ = ["hic_search"]


BLOCK = 16
"""End samples per bounded block."""

_SLACK = 1.0 + 1e-12


@compiled()
def _value(area: float, duration: float) -> float:  # pragma: no cover - compiled
    return area * area * math.sqrt(area) / (duration * math.sqrt(duration))


@compiled()
def _range_max(table: np.ndarray, lo: int, hi: int) -> float:  # pragma: no cover - compiled
    """max(a[lo], ..., a[hi]) from the sparse table."""
    lev = 0
    while (2 << lev) <= hi - lo + 1:
        lev += 1
    return max(table[lev, lo], table[lev, hi - (1 << lev) + 1])


_SLACK2 = _SLACK * _SLACK

_TINY = 1e-290
"""Below this a power of the squared bounds may have lost precision (subnormal): no pruning on it."""


@compiled()
def _beaten(area: float, shortest: float, peak: float, best: float) -> bool:  # pragma: no cover - compiled
    """Whether every end whose area is at most ``area`` and duration at least ``shortest`` (within a range
    whose largest sample is ``peak``) is provably no better than ``best``: min(A^2.5 / D^1.5, A M^1.5)
    (1 + 1e-12) <= best, compared squared."""
    if best <= 0.0:
        return False
    limit = best * best
    a2 = area * area
    by_duration = a2 * a2 * area * _SLACK2
    if by_duration >= _TINY and by_duration <= limit * (shortest * shortest * shortest):
        return True
    by_peak = a2 * (peak * peak * peak) * _SLACK2
    return by_peak >= _TINY and by_peak <= limit


@compiled()
def hic_search(t: np.ndarray, a: np.ndarray, window: float) -> tuple[float, int, int]:  # pragma: no cover - compiled
    """Largest v(i, j) over all sample pairs with 0 < t_j - t_i <= window.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Strictly increasing times [s].
    a : ndarray, shape (n,)
        |acceleration| [g], non-negative.
    window : float
        Largest window, tolerance included [s].

    Returns
    -------
    (value, i, j) : (float, int, int)
        The HIC and the sample indices of its window (0, 0, 0 when no pair
        of samples lies within the window).
    """
    n = t.size
    cum = np.empty(n)
    cum[0] = 0.0
    for k in range(1, n):
        cum[k] = cum[k - 1] + 0.5 * (a[k] + a[k - 1]) * (t[k] - t[k - 1])
    jmax = np.empty(n, dtype=np.int64)
    j = 0
    span = 1
    for i in range(n):
        if j < i:
            j = i
        while j + 1 < n and t[j + 1] - t[i] <= window:
            j += 1
        jmax[i] = j
        span = max(span, j - i + 1)
    # Sparse table of range maxima: level L holds max(a[k], ..., a[k + 2^L - 1]).
    levels = 1
    while (1 << levels) <= span:
        levels += 1
    table = np.empty((levels, n))
    for k in range(n):  # loops, not array expressions: no shape checks to compile
        table[0, k] = a[k]
    for lev in range(1, levels):
        half = 1 << (lev - 1)
        for k in range(n):
            other = table[lev - 1, k + half] if k + half < n else 0.0
            table[lev, k] = max(table[lev - 1, k], other)
    best = 0.0
    bi = 0
    bj = 0
    for i in range(n):
        if jmax[i] > i:
            v = _value(cum[jmax[i]] - cum[i], t[jmax[i]] - t[i])
            if v > best:
                best, bi, bj = v, i, jmax[i]
    for i in range(n):
        last = jmax[i]
        if last == i:
            continue
        ti = t[i]
        ci = cum[i]
        if _beaten(cum[last] - ci, t[i + 1] - ti, _range_max(table, i, last), best):
            continue  # no window from this start can win
        for j0 in range(i + 1, last + 1, BLOCK):
            j1 = min(j0 + BLOCK - 1, last)
            if _beaten(cum[j1] - ci, t[j0] - ti, _range_max(table, i, j1), best):
                continue
            for j in range(j0, j1 + 1):
                area = cum[j] - ci
                duration = t[j] - ti
                if _beaten(area, duration, 0.0, best):  # this pair's own value, squared (no peak bound)
                    continue
                v = _value(area, duration)
                if v > best:
                    best, bi, bj = v, i, j
    return best, bi, bj
