"""Bit casts between a double and a signed 64-bit integer, for compiled code (LLVM bitcasts).

Non-negative doubles order as their bits do, which lets the search kernels compare and pack them
as integers (:mod:`planner.astar`, :mod:`planner.po_flat_pool`)."""

from __future__ import annotations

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
