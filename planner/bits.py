"""Bit casts between a double and a signed 64-bit integer, and a cache prefetch, for compiled code
(LLVM bitcasts and ``llvm.prefetch``).

Non-negative doubles order as their bits do, which lets the search kernels compare and pack them
as integers (:mod:`planner.astar`, :mod:`planner.po_flat_pool`)."""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic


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
