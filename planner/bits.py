"""Bit casts between a double and a signed 64-bit integer, and a cache prefetch, for compiled code
(LLVM bitcasts and ``llvm.prefetch``), and the least and greatest of a row of doubles through
their order keys.

Non-negative doubles order as their bits do, which lets the search kernels compare and pack them
as integers (:mod:`planner.astar`, :mod:`planner.po_flat_pool`); every double orders as its key
(:func:`order_key`). numba compiles a ``min`` or ``max`` reduction over doubles to a scalar loop,
fast math or not; over the keys it vectorises: 21-23 ns against 118-121 ns for 295 doubles here
(a scratch loop, with ``np.min`` as slow as the plain loop)."""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

#: Bits of ``+inf`` as a signed 64-bit integer (the largest key of a non-negative double, and its key).
INF_BITS = 0x7FF0000000000000
_SIGN_FLIP = 0x7FFFFFFFFFFFFFFF
#: The key of ``-inf`` (:func:`order_key`).
NEG_INF_KEY = -INF_BITS - 1


@intrinsic
def float_bits(typingctx, x):  # noqa: ANN001, ANN201, ARG001
    """The bits of a double as a signed 64-bit integer (compiled code only)."""
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202, ARG001
        return builder.bitcast(args[0], context.get_value_type(types.int64))

    return sig, codegen


@intrinsic
def bits_float(typingctx, b):  # noqa: ANN001, ANN201, ARG001
    """The double whose bits are the signed 64-bit integer ``b`` (compiled code only)."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202, ARG001
        return builder.bitcast(args[0], context.get_value_type(types.float64))

    return sig, codegen


@intrinsic
def prefetch(typingctx, a, i):  # noqa: ANN001, ANN201, ARG001
    """Ask the cache for element ``i`` (flat, in memory order) of the C-contiguous array ``a``, to be
    read soon (``llvm.prefetch``: a hint, no effect on results; compiled code only)."""
    if not isinstance(a, types.Array) or a.layout != "C" or not isinstance(i, types.Integer):
        return None
    sig = types.void(a, i)

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202, ARG001
        data = context.make_array(signature.args[0])(context, builder, value=args[0]).data
        ptr = builder.gep(data, [args[1]])
        i32 = ir.IntType(32)
        fn = builder.module.declare_intrinsic("llvm.prefetch", [ptr.type],
                                              ir.FunctionType(ir.VoidType(), (ptr.type, i32, i32, i32)))
        builder.call(fn, (ptr, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)))  # read, keep, data
        return context.get_dummy_value()

    return sig, codegen


@njit(cache=True, inline="always")
def order_key(b: int) -> int:
    """Order-preserving map of a double's bits to a signed integer (an involution: the key's key is
    the bits). ``-0.0`` keys just below ``+0.0``."""
    return b ^ ((b >> 63) & _SIGN_FLIP)


@njit(cache=True, inline="always")
def least(x: np.ndarray, r: int, count: int) -> float:
    """The least of the first ``count`` doubles of row ``r`` of ``x`` (``+inf`` if none): one vector
    pass over their keys (see the module docstring; the int64 view it makes costs nothing where
    numba's reference counting is off, as in the kernels' helpers that call it)."""
    bits = x.view(np.int64)
    lo = np.int64(INF_BITS)
    for i in range(count):
        lo = min(order_key(bits[r, i]), lo)
    return bits_float(order_key(lo))


@njit(cache=True, inline="always")
def greatest_below(x: np.ndarray, r: int, count: int, bound: float) -> float:
    """The greatest of the first ``count`` doubles of row ``r`` of ``x`` that are below ``bound``
    (``-inf`` if none): one vector pass over their keys, as :func:`least`."""
    bits = x.view(np.int64)
    top = np.int64(NEG_INF_KEY)
    for i in range(count):
        top = max(top, order_key(bits[r, i]) if x[r, i] < bound else np.int64(NEG_INF_KEY))
    return bits_float(order_key(top))
