"""Elementary functions in plain arithmetic, for one value and for a block of lanes alike.

The C library's ``sin``, ``cos`` and ``tanh`` take one number at a time, so
a block of crashes (:mod:`._lanes`) would call them lane by lane. Written
here once, in additions, multiplications, divisions and exact roundings of
their argument, numba compiles them for a ``float`` and for a
:class:`~._lanes.Lanes` block, and the CPU evaluates a whole block in
vector instructions. A lane of a block goes through the same IEEE
operations in the same order as one value (nothing is contracted into a
fused multiply-add), so both give the same bits.

The methods are the textbook ones: the argument reduced by an integer
multiple of ln 2 or pi/2 (the constant split in parts whose products with
the integer are exact, after Cody and Waite), a Taylor polynomial on the
reduced range (evaluated by Estrin's scheme, truncated where the next term
is below a hundredth of a unit in the last place), and the result rebuilt
from the integer. Against Python's ``math`` on 400,000 arguments each
(``tests/test_vmath.py``): ``cos`` within 1 unit in the last place and
``sin`` within 2 for |x| <= 4 (``sin`` within 7 near the zeros of larger
arguments, 2.2e-16 absolute), ``expm1`` within 2, ``tanh`` within 3 (3.3e-16
absolute).

The exponential and the logarithm stay the C library's (:func:`._lanes.vexp`,
:func:`._lanes.vlog`): without its tables, a polynomial logarithm needs a
division and made the one-crash kernel some 20 % slower than it gained
for a block.

Valid ranges: the whole double range for ``vexpm1`` and ``vtanh`` (with the C
library's infinities, zeros and NaNs); ``vsincos`` reduces exactly for |x| <
2^20 pi / 2 (1.6e6 rad) and loses accuracy beyond (a crash's angles stay
below a few radians).
"""

from __future__ import annotations

import math
from typing import Any

from ._compile import compiled
from ._lanes import scale2, vfloor, vrint, where

__all__ = ["vexpm1", "vsincos", "vtanh"]

_INV_LN2 = 1.0 / math.log(2.0)
_LN2_HI = 6.93147180369123816490e-01
"""ln 2 to 32 bits (the low 21 bits of its significand zero): k ln2_hi is exact for |k| < 2^21."""
_LN2_LO = 1.90821492927058770002e-10
"""The next 53 bits of ln 2."""

_TWO_OVER_PI = 2.0 / math.pi
_PIO2_1 = 1.57079632673412561417e00
"""pi / 2 to 33 bits."""
_PIO2_2 = 6.07710050630396597660e-11
"""The next 33 bits of pi / 2."""
_PIO2_3 = 2.02226624871116645580e-21
"""The rest of pi / 2."""

_F = [1.0 / math.factorial(n) for n in range(20)]
"""1 / n!, the Taylor coefficients of exp (and with alternating signs those of sin and cos)."""

_EXP_OVER = 709.782712893384
"""Above this exp overflows."""

_E2, _E3, _E4, _E5, _E6, _E7, _E8 = _F[2], _F[3], _F[4], _F[5], _F[6], _F[7], _F[8]
_E9, _E10, _E11, _E12, _E13, _E14 = _F[9], _F[10], _F[11], _F[12], _F[13], _F[14]
_S1, _S2, _S3, _S4, _S5, _S6, _S7, _S8 = (-_F[3], _F[5], -_F[7], _F[9], -_F[11], _F[13], -_F[15], _F[17])
_C2, _C3, _C4, _C5, _C6, _C7, _C8 = (_F[4], -_F[6], _F[8], -_F[10], _F[12], -_F[14], _F[16])


@compiled(inline=True)
def _expm1_reduced(r: Any) -> Any:  # pragma: no cover - compiled
    """exp(r) - 1 for |r| <= ln(2) / 2, to r^14 / 14! (the next term below 1e-19 relative), by Estrin's scheme."""
    r2 = r * r
    r4 = r2 * r2
    low = (_E2 + _E3 * r) + r2 * (_E4 + _E5 * r) + r4 * ((_E6 + _E7 * r) + r2 * (_E8 + _E9 * r))
    high = ((_E10 + _E11 * r) + r2 * (_E12 + _E13 * r)) + r4 * _E14
    return r + r2 * (low + (r4 * r4) * high)


@compiled(inline=True)
def _reduce_ln2(x: Any) -> tuple[Any, Any]:  # pragma: no cover - compiled
    """(k, r) with x = k ln 2 + r, k an integer (as a float), |r| <= ln(2) / 2."""
    k = vrint(x * _INV_LN2)
    return k, (x - k * _LN2_HI) - k * _LN2_LO


@compiled(inline=True)
def vexpm1(x: Any) -> Any:  # pragma: no cover - compiled
    """e^x - 1 (``math.expm1``), accurate near 0, for one value or a block."""
    k, r = _reduce_ln2(x)
    y = scale2(_expm1_reduced(r), k) + (scale2(1.0, k) - 1.0)  # 2^k (e^r - 1) + (2^k - 1)
    y = where(x > _EXP_OVER, math.inf, y)
    y = where(x < -40.0, -1.0, y)  # e^x below half a unit of 1
    return where(x != x, x, y)


@compiled(inline=True)
def vsincos(x: Any) -> tuple[Any, Any]:  # pragma: no cover - compiled
    """(sin x, cos x) from one reduction x = k pi / 2 + r, |r| <= pi / 4, and the quadrant k mod 4."""
    k = vrint(x * _TWO_OVER_PI)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    z2 = z * z
    z4 = z2 * z2
    ps = ((_S1 + _S2 * z) + z2 * (_S3 + _S4 * z)) + z4 * ((_S5 + _S6 * z) + z2 * (_S7 + _S8 * z))
    pc = ((_C2 + _C3 * z) + z2 * (_C4 + _C5 * z)) + z4 * ((_C6 + _C7 * z) + z2 * _C8)
    s = r + (r * z) * ps
    c = (1.0 - 0.5 * z) + z2 * pc
    q = k - 4.0 * vfloor(0.25 * k)
    sin_x = where(x == 0.0, x, where(q == 0.0, s, where(q == 1.0, c, where(q == 2.0, -s, -c))))  # sin(-0) = -0
    cos_x = where(q == 0.0, c, where(q == 1.0, -s, where(q == 2.0, -c, s)))
    return sin_x, cos_x


@compiled(inline=True)
def vtanh(x: Any) -> Any:  # pragma: no cover - compiled
    """tanh x (``math.tanh``), for one value or a block: -expm1(-2|x|) / (2 + expm1(-2|x|)) with its sign."""
    a = where(x < 0.0, -x, x)
    m = vexpm1(-2.0 * a)
    t = where(a > 22.0, 1.0, -m / (2.0 + m))  # tanh(22) rounds to 1
    return where(x < 0.0, -t, where(x == 0.0, x, t))
