"""Queries of the flat kernel's score index (:mod:`planner.po_flat_index`): the exact range of the
bucketed criterion from its extreme buckets, and the branch and bound that hands the selection
the members whose sum can be within the slack of the smallest."""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.bits import prefetch
from planner.po_flat_index import LEAVES, SHIFT_HI, SHIFT_LO, STACK, key_gap, node_gap, node_key, query_terms


@njit(cache=True, _nrt=False)  # called, not inlined: see "Compile time" in planner.po_flat
def ix_range(b: int, lohi: np.ndarray, ix: tuple) -> None:
    """Exact min and max of criterion ``b`` over the members, and how many attain each, into
    ``lohi[:, b]``, from the lowest and the highest non-empty buckets only (bucketing is monotone in
    ``x_b``, so they hold the extremes; the tree finds them: a node holds members when its root
    key is finite)."""
    hf, _, bk, bf, ixi, _, _, _, _, _ = ix
    if not bf[1, 1] < np.inf:
        return
    for end in range(2):  # 0: the lowest non-empty bucket and its minimum, 1: the highest and its maximum
        i = 1
        while i < ixi[LEAVES]:
            i = 2 * i + (end if bf[2 * i + end, 1] < np.inf else 1 - end)
        k = i - ixi[LEAVES]
        sign = 1.0 if end == 0 else -1.0  # the maximum is the minimum of the negated values
        best = np.inf
        hits = 0.0
        for s in range(bk[0, k], bk[0, k] + bk[1, k]):
            v = sign * hf[s, 1]
            if v < best:
                best = v
                hits = 1.0
            elif v == best:
                hits += 1.0
        lohi[end, b] = sign * best
        lohi[2 + end, b] = hits


@njit(cache=True, inline="always")
def _explore(k: int, q: tuple, slack: float, best: float, ncand: int, ix: tuple,
             buf: np.ndarray) -> tuple[int, float]:
    """Visit bucket ``k``'s heap nodes whose sum can be within ``slack`` of the best so far (the
    smallest upper bound of a sum seen); append the slots of those that can to ``work[1]`` and
    the lower bounds of their sums to ``buf``."""
    hf, _, bk, bf, ixi, ixf, work, _, _, _ = ix
    st = bk[0, k]
    cnt = bk[1, k]
    if cnt == 0:
        return ncand, best
    shift_lo, shift_hi = ixf[SHIFT_LO], ixf[SHIFT_HI]
    edge = node_gap(bf[ixi[LEAVES] + k, q[0]], q)  # a key's least gap in this bucket, plus dr
    cut = _cut(best, slack, q, shift_lo)
    top = 0
    work[0, 0] = 0
    while top >= 0:
        i = work[0, top]
        top -= 1
        s = st + i
        if hf[s, 0] + edge > cut:
            continue
        sc = hf[s, 0] + key_gap(hf[s, 1], q)
        if sc + shift_lo <= best + slack:
            work[1, ncand] = s
            buf[ncand] = sc + shift_lo
            ncand += 1
            best = min(best, sc + shift_hi)
            cut = _cut(best, slack, q, shift_lo)
        c = 2 * i + 1
        if c < cnt:
            top += 1
            work[0, top] = c
            if c + 1 < cnt:
                top += 1
                work[0, top] = c + 1
    return ncand, best


@njit(cache=True, inline="always")
def _cut(best: float, slack: float, q: tuple, shift_lo: float) -> float:
    """The largest :func:`planner.po_flat_index.node_key` of a node that can hold a sum within
    ``slack`` of ``best``: its bound is the node key less ``dr`` plus ``shift_lo``."""
    return best + slack + q[5] - shift_lo


@njit(cache=True, _nrt=False)  # called, not inlined: see "Compile time" in planner.po_flat
def ix_candidates(lo_b: float, hi_b: float, r_b: float, slack: float, ix: tuple, buf: np.ndarray) -> tuple[int, float]:
    """Branch and bound over the tree of buckets (the child with the smaller bound first, nodes
    whose lower bound exceeds the best upper bound found plus ``slack`` cut): ``(candidates,
    smallest upper bound of a sum)``; the candidates' slots are in ``work[1]`` and the lower bounds
    of their sums in ``buf``: every member whose sum is within ``slack`` of the smallest is among
    them (the caller re-scores them).

    At each level the four grandchildren (two cache lines: the tree is line-aligned) are
    prefetched: which child wins is a coin toss, and the fetch hides the next level's load when the
    branch predictor guesses wrong. (A descent without that branch, the child picked by arithmetic,
    was 4-8 % slower in a development variant not kept: the next load then waits for the
    comparison, where a correct guess would have issued it early.) Bounds are compared as node
    keys (:func:`planner.po_flat_index.node_key`, three operations after the load instead of seven)
    against :func:`_cut`; their rounding differs from the sums' by about 1e-16, far inside the
    ``slack`` the caller leaves over its own."""
    _, _, bk, bf, ixi, ixf, _, _, _, _ = ix
    leaves = ixi[LEAVES]
    stack = bk[3]  # nodes put aside, and their node keys in ixf[STACK:]
    best = np.inf
    ncand = 0
    top = -1
    shift_lo = ixf[SHIFT_LO]
    q = query_terms(lo_b, hi_b, r_b, ix)
    cut = np.inf
    i = 1
    bi = node_key(bf, 1, q)
    while True:
        if bi <= cut:  # for empty nodes (key inf) only before the first bucket is explored
            if i >= leaves:
                ncand, best = _explore(i - leaves, q, slack, best, ncand, ix, buf)
                cut = _cut(best, slack, q, shift_lo)
            else:  # down the child with the smaller bound; the other aside if it can hold an answer
                a = 2 * i
                g = min(2 * a, bf.shape[0] - 4)  # both children's children, fetched meanwhile
                prefetch(bf, 4 * g)
                prefetch(bf, 4 * g + 8)
                c = a + 1
                ba, bc = node_key(bf, a, q), node_key(bf, c, q)
                if bc < ba:
                    a, c, ba, bc = c, a, bc, ba
                if bc <= cut:
                    top += 1
                    stack[top] = c
                    ixf[STACK + top] = bc
                i, bi = a, ba
                continue
        if top < 0:
            break
        i, bi = stack[top], ixf[STACK + top]
        top -= 1
    return ncand, best
