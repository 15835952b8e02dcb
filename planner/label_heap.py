"""Growable numba arrays and the 4-ary heap of label rows shared by the search kernels (BOA*, LTMOA*,
the lattice A* of :mod:`planner.min_cost`)."""

from __future__ import annotations

import numpy as np
from numba import njit

# ----------------------------------------------------------------------------- numba helpers

#: Kernel status codes.
STATUS_OK = 0
STATUS_TOO_MANY = 1


@njit(cache=True)
def grow_f(a: np.ndarray, cap: int) -> np.ndarray:
    out = np.empty(cap, dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


@njit(cache=True, inline="always")
def append_int(a, n, value):  # noqa: ANN001, ANN202
    """Append ``value`` at position ``n`` of ``a`` (doubling it when full); returns ``(a, n + 1)``."""
    if n == a.shape[0]:
        a = grow_f(a, 2 * n)
    a[n] = value
    return a, n + 1


@njit(cache=True)
def grow_f2(a: np.ndarray, cap: int) -> np.ndarray:
    """A ``cap``-row copy of 2-D ``a`` (rows past ``a``'s uninitialised)."""
    out = np.empty((cap, a.shape[1]), dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


#: Arity of the open lists (a 4-ary heap is shallower and reads children from one row block).
ARITY = 4
#: Columns of a BOA* open-list row: f1, f2, label id (tie-break), g1, g2 (the cell is the label's).
BOA_ROW = 5


@njit(cache=True, inline="always")
def row_less(h, a, b, nkey):  # noqa: ANN001, ANN202
    """Lexicographic order of open-list rows ``a`` and ``b`` over their first ``nkey`` columns."""
    for j in range(nkey):
        if h[a, j] != h[b, j]:
            return h[a, j] < h[b, j]
    return False


@njit(cache=True, inline="always")
def row_copy(h, dst, src, ncol):  # noqa: ANN001, ANN202
    """Copy open-list row ``src`` to ``dst`` element by element (no slice views in the hot loop)."""
    for z in range(ncol):
        h[dst, z] = h[src, z]


@njit(cache=True, inline="always")
def heap_pop(h, size, nkey, ncol):  # noqa: ANN001, ANN202
    """Drop row 0 of an ``ARITY``-ary heap of ``size`` rows (the caller has read it); returns the new
    size. Rows are ordered by their first ``nkey`` of ``ncol`` columns; the last row of ``h`` is
    scratch. (Inlined, so constant ``nkey``/``ncol`` unroll the row loops.)"""
    size -= 1
    if size == 0:
        return size
    tmp = h.shape[0] - 1
    row_copy(h, tmp, size, ncol)
    i = 0
    while True:
        c = ARITY * i + 1
        if c >= size:
            break
        best = c
        for q in range(c + 1, min(c + ARITY, size)):
            if row_less(h, q, best, nkey):
                best = q
        if row_less(h, best, tmp, nkey):
            row_copy(h, i, best, ncol)
            i = best
        else:
            break
    row_copy(h, i, tmp, ncol)
    return size


@njit(cache=True, inline="always")
def heap_push(h, size, nkey, ncol):  # noqa: ANN001, ANN202
    """Add the row written into the scratch row (the last of ``h``) to the heap; returns the new size."""
    tmp = h.shape[0] - 1
    i = size
    while i > 0:
        p = (i - 1) // ARITY
        if row_less(h, tmp, p, nkey):
            row_copy(h, i, p, ncol)
            i = p
        else:
            break
    row_copy(h, i, tmp, ncol)
    return size + 1
