"""The Pareto front of the flat kernel's open list (:mod:`planner.po_flat`): one vector pass of sign
tests per dominance query, and the lists of the open cells each front cell dominates."""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.po_flat_pool import _SAFE_FAST, NCRIT, _pool_add, _pool_remove


@njit(cache=True, fastmath=_SAFE_FAST, inline="always")
def _probe(x: np.ndarray, count: int, a0: float, a1: float, a2: float, a3: float,
           down: bool) -> tuple[int, int, int]:
    """One vector pass comparing the vector ``a`` with every member: ``(w, d, top)`` with ``w`` the
    position of a member that dominates ``a`` (the last one; -1 if none), ``d`` the number of
    members ``a`` dominates and ``top`` the position of the last of them (both only with ``down``).

    Dominance (weakly better everywhere, strictly somewhere) from the signs of the differences
    ``x - a``: ``fl(x - a)`` has the sign of ``x - a`` for finite doubles, so a member dominates
    ``a`` when the largest difference is ``<= 0`` and the smallest ``< 0``, and ``a`` dominates it
    when the smallest is ``>= 0`` and the largest ``> 0``.
    """
    best = np.int64(0)
    d = np.int64(0)
    top = np.int64(0)
    for i in range(count):
        d0 = x[0, i] - a0
        d1 = x[1, i] - a1
        d2 = x[2, i] - a2
        d3 = x[3, i] - a3
        hi = max(max(d0, d1), max(d2, d3))
        lo = min(min(d0, d1), min(d2, d3))
        best = max(best, (i + 1) * (np.int64(hi <= 0.0) & np.int64(lo < 0.0)))
        if down:
            under = np.int64(lo >= 0.0) & np.int64(hi > 0.0)
            d += under
            top = max(top, (i + 1) * under)
    return best - 1, d, top - 1


@njit(cache=True, inline="always")
def _dominated_member(x: np.ndarray, i: int, a0: float, a1: float, a2: float, a3: float) -> bool:
    """Whether the vector ``a`` dominates member ``i``."""
    le = (a0 <= x[0, i]) & (a1 <= x[1, i]) & (a2 <= x[2, i]) & (a3 <= x[3, i])
    lt = (a0 < x[0, i]) | (a1 < x[1, i]) | (a2 < x[2, i]) | (a3 < x[3, i])
    return le & lt


@njit(cache=True, inline="always")
def _link_after(nxt: np.ndarray, prv: np.ndarray, head: int, v: int) -> None:
    """Insert ``v`` right after ``head`` (a sentinel) in its circular list."""
    a = nxt[head]
    nxt[head] = v
    prv[v] = head
    nxt[v] = a
    prv[a] = v


@njit(cache=True, inline="always")
def _unlink(nxt: np.ndarray, prv: np.ndarray, v: int) -> None:
    a = prv[v]
    b = nxt[v]
    nxt[a] = b
    prv[b] = a


@njit(cache=True, inline="always")
def _front_enter(v: int, cn: np.ndarray, order_of: np.ndarray, x: np.ndarray, pid: np.ndarray,
                 pord: np.ndarray, pos: np.ndarray, count: int, lohi: np.ndarray, dirty: np.ndarray,
                 nxt: np.ndarray, prv: np.ndarray, n: int, ix: tuple) -> int:
    """Open cell ``v`` (criteria in ``cn[v]``) joins the front or the list of a front cell that
    dominates it; returns the new front size."""
    a0, a1, a2, a3 = cn[v, 0], cn[v, 1], cn[v, 2], cn[v, 3]
    w, d, top = _probe(x, count, a0, a1, a2, a3, True)
    if w >= 0:
        _link_after(nxt, prv, n + pid[w], v)
        pos[v] = -1
        return count
    head = n + v
    nxt[head] = head
    prv[head] = head
    i = top  # descending from the last dominated member: one moved into a hole comes from above,
    while d > 0:  # where none is dominated; stop at the d-th
        if _dominated_member(x, i, a0, a1, a2, a3):
            d -= 1
            f = pid[i]
            count = _pool_remove(f, x, pid, pord, pos, count, lohi, dirty, ix)
            fh = n + f
            if nxt[fh] != fh:  # splice f's list into v's
                first = nxt[fh]
                last = prv[fh]
                after = nxt[head]
                nxt[head] = first
                prv[first] = head
                nxt[last] = after
                prv[after] = last
            _link_after(nxt, prv, head, f)
        i -= 1
    return _pool_add(v, cn, order_of, x, pid, pord, pos, count, lohi, dirty, ix)


@njit(cache=True, inline="always")
def _lex_less(cn: np.ndarray, a: int, b: int) -> bool:
    for c in range(NCRIT):
        if cn[a, c] != cn[b, c]:
            return cn[a, c] < cn[b, c]
    return False


@njit(cache=True, inline="always")
def _front_leave(v: int, cn: np.ndarray, order_of: np.ndarray, x: np.ndarray, pid: np.ndarray,
                 pord: np.ndarray, pos: np.ndarray, count: int, lohi: np.ndarray, dirty: np.ndarray,
                 nxt: np.ndarray, prv: np.ndarray, n: int, tmp: np.ndarray, ix: tuple) -> int:
    """Open cell ``v`` leaves the structure; the cells it held in its list are re-checked."""
    if pos[v] < 0:
        _unlink(nxt, prv, v)
        return count
    count = _pool_remove(v, x, pid, pord, pos, count, lohi, dirty, ix)
    head = n + v
    nc = 0
    y = nxt[head]
    while y != head:
        tmp[nc] = y
        nc += 1
        y = nxt[y]
    nxt[head] = head
    prv[head] = head
    for i in range(1, nc):  # insertion sort, lexicographic (lists are short)
        z = tmp[i]
        j = i - 1
        while j >= 0 and _lex_less(cn, z, tmp[j]):
            tmp[j + 1] = tmp[j]
            j -= 1
        tmp[j + 1] = z
    for i in range(nc):
        z = tmp[i]
        a0, a1, a2, a3 = cn[z, 0], cn[z, 1], cn[z, 2], cn[z, 3]
        w = _probe(x, count, a0, a1, a2, a3, False)[0]
        if w >= 0:
            _link_after(nxt, prv, n + pid[w], z)
            pos[z] = -1
        else:
            zh = n + z
            nxt[zh] = zh
            prv[zh] = zh
            count = _pool_add(z, cn, order_of, x, pid, pord, pos, count, lohi, dirty, ix)
    return count
