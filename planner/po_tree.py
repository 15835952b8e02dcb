"""A fixed k-d tree over the grid whose nodes keep each criterion's min and max over the open list (or
its front): exact normalisation ranges from the root and branch-and-bound selection of the smallest
normalised sum (:mod:`planner.astar_po`)."""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.po_reference import MODE_MATLAB

# ---------------------------------------------------------------------------------------------
# The indexed kernel: a static spatial tree over the grid with per-node criterion bounds.
# ---------------------------------------------------------------------------------------------

#: Largest number of cells in one leaf of the spatial tree (a leaf is scanned cell by cell).
LEAF_CELLS = 16


@njit(cache=True)
def build_tree(height: int, width: int, leaf_cells: int = LEAF_CELLS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Static k-d tree over the grid's cells: ``(rect, links, leaf_of)``.

    Node 0 is the root; ``rect[i] = (r0, r1, c0, c1)`` is node ``i``'s half-open rectangle of
    cells, ``links[i] = (left, right, up)`` (-1 where absent; children have larger indices than
    their parent), and ``leaf_of[v]`` the leaf holding flat cell ``v``. A rectangle of more than
    ``leaf_cells`` cells is halved across its longer side.
    """
    n = height * width
    cap = 2 * (n // max(1, leaf_cells // 2)) + 8
    rect = np.empty((cap, 4), np.int64)
    links = np.full((cap, 3), -1, np.int64)
    leaf_of = np.empty(n, np.int64)
    rect[0, 0] = 0
    rect[0, 1] = height
    rect[0, 2] = 0
    rect[0, 3] = width
    count = 1
    i = 0
    while i < count:
        r0, r1, c0, c1 = rect[i, 0], rect[i, 1], rect[i, 2], rect[i, 3]
        if (r1 - r0) * (c1 - c0) > leaf_cells:
            a = count
            b = count + 1
            rect[a] = rect[i]
            rect[b] = rect[i]
            if r1 - r0 >= c1 - c0:
                mid = r0 + (r1 - r0) // 2
                rect[a, 1] = mid
                rect[b, 0] = mid
            else:
                mid = c0 + (c1 - c0) // 2
                rect[a, 3] = mid
                rect[b, 2] = mid
            links[i, 0] = a
            links[i, 1] = b
            links[a, 2] = i
            links[b, 2] = i
            count += 2
        else:
            for r in range(r0, r1):
                for c in range(c0, c1):
                    leaf_of[r * width + c] = i
        i += 1
    return rect[:count].copy(), links[:count].copy(), leaf_of


@njit(cache=True, inline="always")
def _dominates_row(cn: np.ndarray, a: int, b: int, k: int) -> bool:
    """Row ``a`` of ``cn`` dominates row ``b`` (weakly better everywhere, strictly somewhere)."""
    strict = False
    for c in range(k):
        x = cn[a, c]
        y = cn[b, c]
        if x > y:
            return False
        if x < y:
            strict = True
    return strict


@njit(cache=True)
def _agg_add(v: int, cn: np.ndarray, amin: np.ndarray, amax: np.ndarray, links: np.ndarray,
             leaf_of: np.ndarray, with_max: bool = True) -> None:
    """Cell ``v`` joined the set whose per-node bounds are ``amin``/``amax``: widen them up to the
    root; a column that does not change at a node does not change above it either."""
    kk = amin.shape[1]
    node = leaf_of[v]
    lo_mask = (1 << kk) - 1
    hi_mask = lo_mask if with_max else 0
    while node >= 0:
        for c in range(kk):
            x = cn[v, c]
            if (lo_mask >> c) & 1:
                if x < amin[node, c]:
                    amin[node, c] = x
                else:
                    lo_mask &= ~(1 << c)
            if (hi_mask >> c) & 1:
                if x > amax[node, c]:
                    amax[node, c] = x
                else:
                    hi_mask &= ~(1 << c)
        if lo_mask == 0 and hi_mask == 0:
            return
        node = links[node, 2]


@njit(cache=True)
def _agg_remove(v: int, mem: np.ndarray, cn: np.ndarray, amin: np.ndarray, amax: np.ndarray,
                rect: np.ndarray, links: np.ndarray, leaf_of: np.ndarray, width: int, scratch: np.ndarray,
                with_max: bool = True) -> None:
    """Cell ``v`` left the set (``mem[v] != 1`` already): recompute the bounds it may have set.

    Only the columns where ``v`` attains its leaf's bound can change (none: nothing to do); the
    leaf is rescanned for them, and each ancestor recombines them from its two children until
    none changes.
    """
    kk = amin.shape[1]
    node = leaf_of[v]
    lo_mask = 0
    hi_mask = 0
    for c in range(kk):
        x = cn[v, c]
        if x <= amin[node, c]:
            lo_mask |= 1 << c
        if with_max and x >= amax[node, c]:
            hi_mask |= 1 << c
    if lo_mask == 0 and hi_mask == 0:
        return
    lo = scratch[:kk]
    hi = scratch[kk : 2 * kk]
    lo[:] = np.inf
    hi[:] = -np.inf
    for r in range(rect[node, 0], rect[node, 1]):
        for col in range(rect[node, 2], rect[node, 3]):
            u = r * width + col
            if mem[u] == 1:
                for c in range(kk):
                    x = cn[u, c]
                    if x < lo[c]:
                        lo[c] = x
                    if x > hi[c]:
                        hi[c] = x
    while True:
        for c in range(kk):
            if (lo_mask >> c) & 1:
                if lo[c] != amin[node, c]:
                    amin[node, c] = lo[c]
                else:
                    lo_mask &= ~(1 << c)
            if (hi_mask >> c) & 1:
                if hi[c] != amax[node, c]:
                    amax[node, c] = hi[c]
                else:
                    hi_mask &= ~(1 << c)
        if lo_mask == 0 and hi_mask == 0:
            return
        node = links[node, 2]
        if node < 0:
            return
        a = links[node, 0]
        b = links[node, 1]
        for c in range(kk):
            if (lo_mask >> c) & 1:
                lo[c] = min(amin[a, c], amin[b, c])
            if (hi_mask >> c) & 1:
                hi[c] = max(amax[a, c], amax[b, c])


@njit(cache=True)
def _bound_coefficients(amin: np.ndarray, amax: np.ndarray, lo: np.ndarray, span: np.ndarray, k: int,
                        mode: int, coef: np.ndarray) -> float:
    """Coefficients of the linear lower bound of the score over a tree node (see :func:`_bound`):
    ``coef[:k + 1]`` multiply the node's minima (column ``k`` is ``g + h``), ``coef[k + 1]`` is the
    constant and the return value the margin that covers rounding.

    With ``w = 1 / span`` and ``lam = min(w_g, w_h)``: ``w_g (g - lo_g) + w_h (h - lo_h) =
    lam ((g + h) - lo_g - lo_h) + (w_g - lam) (g - lo_g) + (w_h - lam) (h - lo_h)``, each term
    bounded below by the node's minima (the open list's ``g`` and ``h`` are anti-correlated, so
    the lower corner alone is loose). The margin is far above the rounding error of the bound and
    of a score, far below any difference pruning relies on.
    """
    coef[:] = 0.0
    if mode == MODE_MATLAB:
        coef[0] = 1.0
        return 0.0
    w = coef[k + 2:]  # scratch past the coefficients (no allocation: the slice runs without NRT)
    w[:] = 0.0
    for c in range(k):
        if span[c] > 0:
            w[c] = 1.0 / span[c]
    lam = min(w[0], w[1])
    coef[0] = w[0] - lam
    coef[1] = w[1] - lam
    coef[k] = lam
    const = 0.0
    mag = 0.0
    for c in range(k):
        if c >= 2:
            coef[c] = w[c]
        const -= w[c] * lo[c]
        mag += w[c] * max(abs(amin[0, c]), abs(amax[0, c]))
    coef[k + 1] = const
    return 1e-9 + 1e-12 * (mag + abs(const))


@njit(cache=True, inline="always")
def _bound(amin: np.ndarray, node: int, coef: np.ndarray, margin: float, k: int) -> float:
    """Lower bound of the score over a tree node's members (``inf`` for an empty node):
    ``coef . minima + constant - margin``; never above a member's score as
    :func:`_select_indexed` computes it (see :func:`_bound_coefficients`)."""
    if amin[node, 0] == np.inf:
        return np.inf
    s = coef[k + 1]
    for c in range(k + 1):
        s += coef[c] * amin[node, c]
    return s - margin


@njit(cache=True)
def _select_indexed(cn: np.ndarray, mem: np.ndarray, order_of: np.ndarray, amin: np.ndarray,
                    amax: np.ndarray, rect: np.ndarray, links: np.ndarray, width: int, k: int,
                    mode: int, stack_n: np.ndarray, stack_b: np.ndarray, seeds: np.ndarray,
                    nseeds: int) -> int:
    """Member with the smallest score (ties: smallest ``order_of``), by branch and bound.

    The members are the cells with ``mem == 1`` whose bounds the tree holds in ``amin``/``amax``
    (the open list for ``astar-norm``, its front otherwise). Scores are those of
    :func:`_argmin_normalised` over the members, computed the same way (``MODE_MATLAB``: ``g``).
    Depth first, nearer child first; a node is skipped when its bound exceeds the best score.
    The members among ``seeds[:nseeds]`` (the cells the last expansion opened: often the next
    choice) are scored first, so that pruning starts with a good incumbent.
    """
    lo = stack_b[-8:-4]
    span = stack_b[-4:]
    coef = stack_b[-32:-8]  # k + 2 coefficients, then k scratch
    for c in range(k):
        lo[c] = amin[0, c]
        span[c] = amax[0, c] - amin[0, c]
    margin = _bound_coefficients(amin, amax, lo, span, k, mode, coef)
    best = -1
    best_s = np.inf
    best_o = 0
    for i in range(nseeds):
        u = seeds[i]
        if mem[u] != 1:
            continue
        if mode == MODE_MATLAB:
            s = cn[u, 0]
        else:
            s = 0.0
            for c in range(k):
                if span[c] > 0:
                    s += (cn[u, c] - lo[c]) / span[c]
        if s < best_s or (s == best_s and order_of[u] < best_o):
            best = u
            best_s = s
            best_o = order_of[u]
    sp = 0
    b = _bound(amin, 0, coef, margin, k)
    if b == np.inf:
        return -1
    stack_n[0] = 0
    stack_b[0] = b
    sp = 1
    while sp > 0:
        sp -= 1
        node = stack_n[sp]
        if stack_b[sp] > best_s:
            continue
        left = links[node, 0]
        if left < 0:
            for r in range(rect[node, 0], rect[node, 1]):
                for col in range(rect[node, 2], rect[node, 3]):
                    u = r * width + col
                    if mem[u] != 1:
                        continue
                    if mode == MODE_MATLAB:
                        s = cn[u, 0]
                    else:
                        s = _bound(cn, u, coef, margin, k)  # cheap filter (no division)
                        if s > best_s:
                            continue
                        s = 0.0
                        for c in range(k):
                            if span[c] > 0:
                                s += (cn[u, c] - lo[c]) / span[c]
                    if s < best_s or (s == best_s and order_of[u] < best_o):
                        best = u
                        best_s = s
                        best_o = order_of[u]
            continue
        right = links[node, 1]
        bl = _bound(amin, left, coef, margin, k)
        br = _bound(amin, right, coef, margin, k)
        if bl > br:  # push the farther child first, so that the nearer one is searched first
            left, right = right, left
            bl, br = br, bl
        if br <= best_s and br < np.inf:
            stack_n[sp] = right
            stack_b[sp] = br
            sp += 1
        if bl <= best_s and bl < np.inf:
            stack_n[sp] = left
            stack_b[sp] = bl
            sp += 1
    return best
