"""Lanes: several crashes' numbers in one SIMD register, for compiled code written once.

The crash model's right-hand side is written once, in plain arithmetic on
its values, and numba compiles it twice: for one crash, where each value is a
``float``, and for a block of :data:`LANES` crashes, where each value is a
:class:`Lanes` value, an LLVM vector ``<LANES x double>`` that the CPU adds,
multiplies, divides and takes square roots of in one instruction per block
(8 crashes per AVX-512 register, 4 per AVX2 register pair).

Every lane goes through the same IEEE operations as the scalar code, in the
same order: +, -, *, / and sqrt are correctly rounded whatever the vector
width, sin, cos and tanh are written in those operations too (:mod:`._vmath`),
exp and log are the C library's, called lane by lane, and no operation is
contracted into a fused multiply-add (numba compiles without fast-math). A
crash computed in a lane of a block is therefore bit-identical to the same
crash computed alone.

The source the two share uses a few generic helpers instead of Python's
branches and builtins, since a block has no single truth value:

* :func:`where` (``numpy.where`` for one value or a block), :func:`vmin`,
  :func:`vmax`;
* :func:`vsqrt`, :func:`vexp`, :func:`vlog`, and for :mod:`._vmath` exact
  roundings (:func:`vrint`, :func:`vfloor`) and a scaling by a power of two
  (:func:`scale2`);
* :func:`get` and :func:`put`: ``x[i]`` of a 1-D array for one crash, the
  row ``i`` of a ``(n, LANES)`` array for a block;
* comparisons give a ``bool`` for one crash and a :class:`Mask` for a
  block; masks combine with ``&``, ``|`` and ``~``.

A branch on a value every lane shares (the time, a parameter that is the
same for the whole block) may stay a Python ``if``.

The helpers compile as small functions of their own, one per type, which
LLVM inlines into their callers: the crash runs as fast as with numba's own
inlining of every call site (``inline="always"``, timed side by side), which
retyped each of the right-hand side's hundreds of calls and took about half
of its compile time (the scalar right-hand side 4.1-6.1 s -> 2.4-2.8 s,
numba's compile events in interleaved runs on one core).
"""

from __future__ import annotations

import math
import operator
from typing import Any

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.core.typing import signature
from numba.extending import intrinsic, models, overload, register_model

__all__ = [
    "LANES",
    "Lanes",
    "Mask",
    "get",
    "put",
    "scale2",
    "splat",
    "vexp",
    "vfloor",
    "vlog",
    "vmax",
    "vmin",
    "vrint",
    "vsqrt",
    "where",
]

LANES = 8
"""Crashes per block: one AVX-512 register of float64 (two AVX2 registers)."""


class LanesType(types.Type):
    """The numba type of a block of ``LANES`` float64 values."""

    def __init__(self) -> None:
        super().__init__(name=f"Lanes{LANES}")


class MaskType(types.Type):
    """The numba type of a block of ``LANES`` truth values (a comparison of blocks)."""

    def __init__(self) -> None:
        super().__init__(name=f"Mask{LANES}")


Lanes = LanesType()
Mask = MaskType()

_VEC = ir.VectorType(ir.DoubleType(), LANES)
_BITS = ir.VectorType(ir.IntType(1), LANES)


@register_model(LanesType)
class _LanesModel(models.PrimitiveModel):
    def __init__(self, dmm: Any, fe_type: Any) -> None:
        super().__init__(dmm, fe_type, _VEC)


@register_model(MaskType)
class _MaskModel(models.PrimitiveModel):
    def __init__(self, dmm: Any, fe_type: Any) -> None:
        super().__init__(dmm, fe_type, _BITS)


def _is_lanes(t: Any) -> bool:
    return isinstance(t, LanesType)


def _is_mask(t: Any) -> bool:
    return isinstance(t, MaskType)


def _is_real(t: Any) -> bool:
    return isinstance(t, (types.Float, types.Integer))


def _splat_value(context: Any, builder: Any, value: Any, fromty: Any) -> Any:
    """An LLVM vector with ``value`` (a float or an integer of type ``fromty``) in every lane."""
    scalar = context.cast(builder, value, fromty, types.float64)
    vec = ir.Constant(_VEC, ir.Undefined)
    for lane in range(LANES):
        vec = builder.insert_element(vec, scalar, ir.Constant(ir.IntType(32), lane))
    return vec


def _as_vector(context: Any, builder: Any, value: Any, ty: Any) -> Any:
    return value if _is_lanes(ty) else _splat_value(context, builder, value, ty)


# --- construction, loads and stores ---------------------------------------------------------------


@intrinsic
def splat(typingctx: Any, value: Any) -> Any:
    """A block with ``value`` (a float) in every lane."""
    if not _is_real(value):
        return None

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return _splat_value(context, builder, args[0], sig.args[0])

    return signature(Lanes, value), codegen


def _row_pointer(context: Any, builder: Any, arrty: Any, arr: Any, row: Any, rowty: Any) -> Any:
    """Pointer to the first element of row ``row`` of a C-contiguous (n, LANES) float64 array."""
    ary = context.make_array(arrty)(context, builder, value=arr)
    index = context.cast(builder, row, rowty, types.intp)
    offset = builder.mul(index, ir.Constant(index.type, LANES))
    return builder.gep(ary.data, [offset])


def _block_array(arr: Any) -> bool:
    return isinstance(arr, types.Array) and arr.ndim == 2 and arr.layout == "C" and arr.dtype == types.float64


@intrinsic
def _load(typingctx: Any, arr: Any, row: Any) -> Any:
    if not (_block_array(arr) and isinstance(row, types.Integer)):
        return None

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        ptr = _row_pointer(context, builder, sig.args[0], args[0], args[1], sig.args[1])
        vec = ir.Constant(_VEC, ir.Undefined)
        for lane in range(LANES):
            value = builder.load(builder.gep(ptr, [ir.Constant(ir.IntType(64), lane)]))
            vec = builder.insert_element(vec, value, ir.Constant(ir.IntType(32), lane))
        return vec

    return signature(Lanes, arr, row), codegen


@intrinsic
def _store(typingctx: Any, arr: Any, row: Any, value: Any) -> Any:
    if not (_block_array(arr) and isinstance(row, types.Integer) and (_is_lanes(value) or _is_real(value))):
        return None

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        ptr = _row_pointer(context, builder, sig.args[0], args[0], args[1], sig.args[1])
        vec = _as_vector(context, builder, args[2], sig.args[2])
        for lane in range(LANES):
            element = builder.extract_element(vec, ir.Constant(ir.IntType(32), lane))
            builder.store(element, builder.gep(ptr, [ir.Constant(ir.IntType(64), lane)]))
        return context.get_dummy_value()

    return signature(types.none, arr, row, value), codegen


def get(x: np.ndarray, i: int) -> Any:
    """``x[i]`` of one crash's 1-D array, or row ``i`` of a block's (n, LANES) array as a block."""
    return x[i] if x.ndim == 1 else x[i, :]


def put(x: np.ndarray, i: int, value: Any) -> None:
    """``x[i] = value`` for one crash, or row ``i`` of a block's (n, LANES) array set to ``value``."""
    x[i] = value


@overload(get)
def _get(x, i):  # type: ignore[no-untyped-def]
    if isinstance(x, types.Array) and x.ndim == 1:
        return lambda x, i: x[i]
    if _block_array(x):
        return lambda x, i: _load(x, i)
    return None


@overload(put)
def _put(x, i, value):  # type: ignore[no-untyped-def]
    if isinstance(x, types.Array) and x.ndim == 1:

        def put_one(x, i, value):  # type: ignore[no-untyped-def]
            x[i] = value

        return put_one
    if _block_array(x):
        return lambda x, i, value: _store(x, i, value)
    return None


# --- arithmetic and comparisons -------------------------------------------------------------------


def _binary(op: Any, emit: Any) -> None:
    """Register ``op`` for (block, block), (block, real) and (real, block); ``emit(builder, a, b)``."""

    @intrinsic
    def vector_op(typingctx: Any, a: Any, b: Any) -> Any:
        if not ((_is_lanes(a) or _is_real(a)) and (_is_lanes(b) or _is_real(b))):
            return None

        def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
            va = _as_vector(context, builder, args[0], sig.args[0])
            vb = _as_vector(context, builder, args[1], sig.args[1])
            return emit(builder, va, vb)

        return signature(Lanes, a, b), codegen

    @overload(op)
    def lanes_op(a, b):  # type: ignore[no-untyped-def]
        if (_is_lanes(a) and (_is_lanes(b) or _is_real(b))) or (_is_real(a) and _is_lanes(b)):
            return lambda a, b: vector_op(a, b)
        return None


_binary(operator.add, lambda b, x, y: b.fadd(x, y))
_binary(operator.sub, lambda b, x, y: b.fsub(x, y))
_binary(operator.mul, lambda b, x, y: b.fmul(x, y))
_binary(operator.truediv, lambda b, x, y: b.fdiv(x, y))
_binary(operator.iadd, lambda b, x, y: b.fadd(x, y))
_binary(operator.isub, lambda b, x, y: b.fsub(x, y))
_binary(operator.imul, lambda b, x, y: b.fmul(x, y))
_binary(operator.itruediv, lambda b, x, y: b.fdiv(x, y))


def _comparison(op: Any, symbol: str, ordered: bool = True) -> None:
    """A lane-wise comparison, with Python's answer for NaN (false, but true for ``!=``: ``ordered`` False)."""

    @intrinsic
    def vector_cmp(typingctx: Any, a: Any, b: Any) -> Any:
        if not ((_is_lanes(a) or _is_real(a)) and (_is_lanes(b) or _is_real(b))):
            return None

        def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
            va = _as_vector(context, builder, args[0], sig.args[0])
            vb = _as_vector(context, builder, args[1], sig.args[1])
            compare = builder.fcmp_ordered if ordered else builder.fcmp_unordered
            return compare(symbol, va, vb)

        return signature(Mask, a, b), codegen

    @overload(op)
    def lanes_cmp(a, b):  # type: ignore[no-untyped-def]
        if (_is_lanes(a) and (_is_lanes(b) or _is_real(b))) or (_is_real(a) and _is_lanes(b)):
            return lambda a, b: vector_cmp(a, b)
        return None


_comparison(operator.lt, "<")
_comparison(operator.le, "<=")
_comparison(operator.gt, ">")
_comparison(operator.ge, ">=")
_comparison(operator.eq, "==")
_comparison(operator.ne, "!=", ordered=False)


@intrinsic
def _neg(typingctx: Any, a: Any) -> Any:
    if not _is_lanes(a):
        return None

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return builder.fneg(args[0])

    return signature(Lanes, a), codegen


@overload(operator.neg)
def _lanes_neg(a):  # type: ignore[no-untyped-def]
    if _is_lanes(a):
        return lambda a: _neg(a)
    return None


def _mask_binary(op: Any, emit: Any) -> None:
    @intrinsic
    def mask_op(typingctx: Any, a: Any, b: Any) -> Any:
        if not (_is_mask(a) and _is_mask(b)):
            return None

        def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
            return emit(builder, args[0], args[1])

        return signature(Mask, a, b), codegen

    @overload(op)
    def masks_op(a, b):  # type: ignore[no-untyped-def]
        if _is_mask(a) and _is_mask(b):
            return lambda a, b: mask_op(a, b)
        return None


_mask_binary(operator.and_, lambda b, x, y: b.and_(x, y))
_mask_binary(operator.or_, lambda b, x, y: b.or_(x, y))


@intrinsic
def _mask_not(typingctx: Any, a: Any) -> Any:
    if not _is_mask(a):
        return None

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return builder.not_(args[0])

    return signature(Mask, a), codegen


@overload(operator.invert)
def _lanes_invert(a):  # type: ignore[no-untyped-def]
    if _is_mask(a):
        return lambda a: _mask_not(a)
    return None


# --- selection ------------------------------------------------------------------------------------


@intrinsic
def _select(typingctx: Any, m: Any, a: Any, b: Any) -> Any:
    if not (_is_mask(m) or isinstance(m, types.Boolean)):
        return None
    if not ((_is_lanes(a) or _is_real(a)) and (_is_lanes(b) or _is_real(b))):
        return None

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        va = _as_vector(context, builder, args[1], sig.args[1])
        vb = _as_vector(context, builder, args[2], sig.args[2])
        flag = args[0] if _is_mask(sig.args[0]) else context.cast(builder, args[0], sig.args[0], types.boolean)
        return builder.select(flag, va, vb)

    return signature(Lanes, m, a, b), codegen


def where(condition: Any, a: Any, b: Any) -> Any:
    """``a`` where ``condition`` holds, else ``b``: a choice for one crash, a lane-wise select for a block."""
    return a if condition else b


@intrinsic
def _choose(typingctx: Any, condition: Any, a: Any, b: Any) -> Any:
    if not (isinstance(condition, types.Boolean) and _is_real(a) and _is_real(b)):
        return None

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        va = context.cast(builder, args[1], sig.args[1], types.float64)
        vb = context.cast(builder, args[2], sig.args[2], types.float64)
        flag = context.cast(builder, args[0], sig.args[0], types.boolean)
        return builder.select(flag, va, vb)

    return signature(types.float64, condition, a, b), codegen


@overload(where)
def _where(condition, a, b):  # type: ignore[no-untyped-def]
    if isinstance(condition, types.Boolean) and _is_real(a) and _is_real(b):
        return lambda condition, a, b: _choose(condition, a, b)
    if _is_mask(condition) or _is_lanes(a) or _is_lanes(b):
        return lambda condition, a, b: _select(condition, a, b)
    return None


def vmax(a: Any, b: Any) -> Any:
    """Python's ``max(a, b)`` (``a`` unless ``b > a``), lane by lane for a block."""
    return b if b > a else a


def vmin(a: Any, b: Any) -> Any:
    """Python's ``min(a, b)`` (``a`` unless ``b < a``), lane by lane for a block."""
    return b if b < a else a


@overload(vmax)
def _vmax(a, b):  # type: ignore[no-untyped-def]
    if _is_real(a) and _is_real(b):
        return lambda a, b: _choose(b > a, b, a)
    if _is_lanes(a) or _is_lanes(b):
        return lambda a, b: _select(b > a, b, a)
    return None


@overload(vmin)
def _vmin(a, b):  # type: ignore[no-untyped-def]
    if _is_real(a) and _is_real(b):
        return lambda a, b: _choose(b < a, b, a)
    if _is_lanes(a) or _is_lanes(b):
        return lambda a, b: _select(b < a, b, a)
    return None


# --- exact roundings and powers of two (for the elementary functions of ``_vmath``) ----------------


def _shape(ty: Any) -> tuple[Any, Any, int | None]:
    """The LLVM double and i64 types of one value (``float64``) or a block, and the lane count (None: one)."""
    if _is_lanes(ty):
        return _VEC, ir.VectorType(ir.IntType(64), LANES), LANES
    return ir.DoubleType(), ir.IntType(64), None


def _constant(llty: Any, lanes: int | None, value: float | int) -> Any:
    element = llty.element if lanes is not None else llty
    return ir.Constant(llty, [ir.Constant(element, value)] * lanes) if lanes is not None else ir.Constant(llty, value)


def _float_or_lanes(a: Any) -> bool:
    return _is_lanes(a) or isinstance(a, types.Float)


def _rounding(name: str, doc: str) -> Any:
    """``llvm.<name>`` of one float64 or of a block (an exact operation: the same bits either way)."""

    @intrinsic
    def rounding(typingctx: Any, a: Any) -> Any:
        if not _float_or_lanes(a):
            return None

        def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
            dty, _, lanes = _shape(sig.args[0])
            value = context.cast(builder, args[0], sig.args[0], types.float64) if lanes is None else args[0]
            suffix = "f64" if lanes is None else f"v{LANES}f64"
            kind = ir.FunctionType(dty, [dty])
            callee = cgutils.get_or_insert_function(builder.module, kind, f"llvm.{name}.{suffix}")
            return builder.call(callee, [value])

        return signature(Lanes if _is_lanes(a) else types.float64, a), codegen

    rounding.__doc__ = doc
    return rounding


vrint = _rounding("rint", "The nearest integer (ties to even), as a float; lane by lane for a block.")
vfloor = _rounding("floor", "The largest integer not above, as a float; lane by lane for a block.")


@intrinsic
def _scale2(typingctx: Any, x: Any, k: Any) -> Any:
    """``x * 2**k`` for an integer-valued ``k`` (a float) in [-2044, 2046], by two exact powers of two.

    ``k`` outside is clamped to it and NaN taken as 0, so that no lane converts an undefined value.
    """
    if not (_float_or_lanes(x) and _float_or_lanes(k)):
        return None
    result = Lanes if _is_lanes(x) or _is_lanes(k) else types.float64

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        dty, ity, lanes = _shape(sig.return_type)
        if lanes is None:
            xv = context.cast(builder, args[0], sig.args[0], types.float64)
            kv = context.cast(builder, args[1], sig.args[1], types.float64)
        else:
            xv = _as_vector(context, builder, args[0], sig.args[0])
            kv = _as_vector(context, builder, args[1], sig.args[1])
        zero = _constant(dty, lanes, 0.0)
        kv = builder.select(builder.fcmp_unordered("uno", kv, kv), zero, kv)
        low, high = _constant(dty, lanes, -2044.0), _constant(dty, lanes, 2046.0)
        kv = builder.select(builder.fcmp_ordered("<", kv, low), low, kv)
        kv = builder.select(builder.fcmp_ordered(">", kv, high), high, kv)
        ki = builder.fptosi(kv, ity)
        k1 = builder.ashr(ki, _constant(ity, lanes, 1))
        k2 = builder.sub(ki, k1)
        bias, shift = _constant(ity, lanes, 1023), _constant(ity, lanes, 52)
        p1 = builder.bitcast(builder.shl(builder.add(k1, bias), shift), dty)
        p2 = builder.bitcast(builder.shl(builder.add(k2, bias), shift), dty)
        return builder.fmul(builder.fmul(xv, p1), p2)

    return signature(result, x, k), codegen


scale2: Any = _scale2  # the intrinsic, called as scale2(x, k) in compiled code


# --- functions ------------------------------------------------------------------------------------


def _unary(fn: Any, name: str, vector_intrinsic: str | None) -> Any:
    """The generic ``v<name>``: ``fn`` for one value; per lane (or one exact vector instruction) for a block."""

    @intrinsic
    def vector_fn(typingctx: Any, a: Any) -> Any:
        if not _is_lanes(a):
            return None

        def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
            if vector_intrinsic is not None:  # correctly rounded, so the same as the scalar instruction
                callee = cgutils.get_or_insert_function(
                    builder.module, ir.FunctionType(_VEC, [_VEC]), f"{vector_intrinsic}.v{LANES}f64"
                )
                return builder.call(callee, [args[0]])
            scalar = context.get_function(fn, signature(types.float64, types.float64))
            vec = ir.Constant(_VEC, ir.Undefined)
            for lane in range(LANES):
                at = ir.Constant(ir.IntType(32), lane)
                value = scalar(builder, [builder.extract_element(args[0], at)])
                vec = builder.insert_element(vec, value, at)
            return vec

        return signature(Lanes, a), codegen

    def generic(a: Any) -> Any:
        return fn(a)

    generic.__name__ = generic.__qualname__ = name
    generic.__doc__ = f"``math.{fn.__name__}`` of one value, lane by lane for a block."

    @overload(generic)
    def _generic(a):  # type: ignore[no-untyped-def]
        if _is_real(a):
            return lambda a: fn(a)
        if _is_lanes(a):
            return lambda a: vector_fn(a)
        return None

    return generic


vsqrt = _unary(math.sqrt, "vsqrt", "llvm.sqrt")
vexp = _unary(math.exp, "vexp", None)
vlog = _unary(math.log, "vlog", None)
