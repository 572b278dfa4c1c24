"""The elementary functions written for blocks: as accurate as the C library's, the same bits in every lane."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from active_airbag._lanes import LANES, get, put
from active_airbag._vmath import vexpm1, vsincos, vtanh


@njit(error_model="numpy")
def _sin_one(x, out):  # type: ignore[no-untyped-def]
    for i in range(x.shape[0]):
        put(out, i, vsincos(get(x, i))[0])


@njit(error_model="numpy")
def _cos_one(x, out):  # type: ignore[no-untyped-def]
    for i in range(x.shape[0]):
        put(out, i, vsincos(get(x, i))[1])


@njit(error_model="numpy")
def _expm1_one(x, out):  # type: ignore[no-untyped-def]
    for i in range(x.shape[0]):
        put(out, i, vexpm1(get(x, i)))


@njit(error_model="numpy")
def _tanh_one(x, out):  # type: ignore[no-untyped-def]
    for i in range(x.shape[0]):
        put(out, i, vtanh(get(x, i)))


SPECIAL = [0.0, -0.0, 1e-300, -1e-300, 5e-324, math.inf, -math.inf, math.nan]

# (kernel, reference, arguments, units in the last place allowed)
CASES = {
    "sin": (_sin_one, math.sin, (-4.0, 4.0), 2.0),
    "sin far": (_sin_one, math.sin, (-1e5, 1e5), 8.0),
    "cos": (_cos_one, math.cos, (-1e5, 1e5), 2.0),
    "expm1": (_expm1_one, math.expm1, (-60.0, 700.0), 2.0),
    "expm1 near 0": (_expm1_one, math.expm1, (-1e-3, 1e-3), 2.0),
    "tanh": (_tanh_one, math.tanh, (-25.0, 25.0), 3.0),
    "tanh near 0": (_tanh_one, math.tanh, (-0.5, 0.5), 3.0),
}


def _reference(fn, x):  # type: ignore[no-untyped-def]
    def one(v: float) -> float:
        try:
            return fn(v)
        except OverflowError:
            return math.inf
        except ValueError:
            return math.nan

    return np.array([one(v) for v in x])


@pytest.mark.parametrize("case", sorted(CASES))
def test_within_a_few_ulp_of_the_c_library_and_the_same_bits_in_a_block(case: str) -> None:
    kernel, reference, (low, high), ulps = CASES[case]
    rng = np.random.default_rng(len(case))
    x = np.concatenate([rng.uniform(low, high, 100_000 - len(SPECIAL)), SPECIAL])
    one = np.empty_like(x)
    kernel(x, one)
    expected = _reference(reference, x)
    finite = np.isfinite(expected)
    np.testing.assert_array_equal(np.isnan(one), np.isnan(expected))
    np.testing.assert_array_equal(one[~finite & ~np.isnan(expected)], expected[~finite & ~np.isnan(expected)])
    error = np.abs(one[finite] - expected[finite]) / np.spacing(np.abs(expected[finite]))
    assert error.max() <= ulps, f"{case}: {error.max()} ulp"
    block = np.empty((x.size // LANES, LANES))
    kernel(np.ascontiguousarray(x.reshape(-1, LANES)), block)
    np.testing.assert_array_equal(block.ravel(), one)  # a lane is one value, bit for bit


def test_signs_and_limits_are_the_c_librarys() -> None:
    out = np.empty(4)
    _tanh_one(np.array([-0.0, 30.0, -30.0, 1e-200]), out)
    assert math.copysign(1.0, out[0]) == -1.0 and out[1] == 1.0 and out[2] == -1.0 and out[3] == 1e-200
    _expm1_one(np.array([-800.0, 710.0, 0.0, -0.0]), out)
    assert out[0] == -1.0 and out[1] == math.inf and out[2] == 0.0
    _sin_one(np.array([-0.0, math.pi / 2, math.pi, 1e-300]), out)
    assert math.copysign(1.0, out[0]) == -1.0 and out[1] == 1.0 and abs(out[2]) < 2e-16 and out[3] == 1e-300
