"""The paper's selection rules: ``astar-norm`` (its normalised A* baseline), ``astar-po``
(A*-PO) and ``astar-po-matlab`` (an ablation reproducing the author's MATLAB code).

All three share the search skeleton of the paper's Alg. 1, kept faithfully:

* **Criteria** of an open node ``n``: ``g`` (path length so far, metres), ``h`` (straight-line
  distance to the goal, metres), ``e`` (normalised elevation of ``n``) and, when the scenario's
  solar criterion is on, ``s = 1 - incidence`` of the move into ``n`` (the 8 heading layers).
* **Goal test when the goal is generated** (Alg. 1 line 9): the search stops as soon as the goal
  is a successor of the expanded node.
* **One label per cell**: each cell holds one ``(g, parent)`` record. A successor is skipped when
  its cell is already open or closed with a ``g`` no larger (lines 13-14: at the same cell ``h``
  and ``e`` are equal, so comparing ``f`` is comparing ``g``); otherwise the record is replaced
  and the cell (re)enters the open list, reopened if it was closed (line 15).
* **Selection** at every expansion (the only difference between the three):

  - ``astar-norm``: each criterion min-max normalised to [0, 1] over the whole open list (a
    criterion with zero range contributes 0); expand the smallest sum.
  - ``astar-po``: the Pareto front (non-dominated set, weak dominance) of the open list over the
    criteria; if it holds one node expand it, else min-max normalise over the front only and
    expand the smallest sum.
  - ``astar-po-matlab``: the front, then the smallest ``g`` on it (the MATLAB code normalises
    columns by their L2 norm, which does not change the order of ``g``), i.e. uniform-cost search.

* **Ties** (equal sums) go to the node that entered the open list first.

Since a node minimising a positively weighted sum is always non-dominated, and a min-max shift
does not move an argmin, ``astar-norm`` and ``astar-po`` differ only through the normalisation
ranges (whole open list versus front); both pick a node on the front at every step.

**The indexed kernel** (:class:`PaperSearch`, :func:`paper_kernel`) makes exactly the choices of
recomputing the front and the normalisation from scratch (:func:`reference_kernel` with
``incremental=False``, the original kernel; tests compare both on random open lists and whole
searches, and fixtures recorded from the original kernel pin expansions and paths):

* A **static k-d tree over the grid** (:func:`build_tree`, leaves of at most 16 cells) holds, per
  node, the minimum and maximum of every criterion and of ``g + h`` over the members below it:
  the open list (``astar-norm``) or its Pareto front (the front rules). Entering a member widens
  the bounds up to the root; leaving rescans one leaf and recombines only the columns the
  member attained, stopping at the first ancestor that does not change.
* **Ranges** are the root's bounds (exact min/max, so the scores are bit-identical).
* **Selection** is branch and bound: depth first, nearer child first, a node pruned when a linear
  lower bound of the score over it (from its minima; see :func:`_bound_coefficients`, a rounding
  margin keeps it below the exact float score) exceeds the best score so far; the cells the last
  expansion opened are scored first. The score of a candidate is computed exactly as before
  (``sum((x - lo) / span)`` in criterion order), ties to the earliest entry.
* **Front** (``astar-po``, ``astar-po-matlab``): every open cell off the front has a *witness*, a
  front cell that dominated it when checked, and sits in its witness's doubly linked list.
  A new or improved cell is checked against the front (its 8 neighbours first, then a tree search
  for a front cell whose bounds allow dominance); if none dominates it, it joins the front and
  the front cells it dominates (tree search on the upper bounds) leave with it as witness. When a
  cell leaves, only the cells in its list are re-checked, in lexicographic order.

Complexity per expansion (``m`` open cells, ``F`` front cells, ``n`` grid cells): bound updates
``O(k log n)`` worst case, usually a few levels; selection and dominance queries visit the tree
nodes whose bounds cannot be ruled out, ``O(log n)`` when the bounds separate the members and
``O(m)`` (resp. ``O(F)``) at worst; the previous kernel was ``Theta(m)`` for ``astar-norm``
(``Theta(m k)`` copy and scan per expansion) and ``Theta(m + F)`` for ``astar-po``. Measured
(``benchmarks/bench_scale.py``): about 80 tree nodes and 10 leaves per selection with ~700-2000
open cells on the 1000x1000 goal map; the bounds are loose where the open list's scores are close
(the frontier of these searches is nearly level in ``g + h``) and where ``s`` varies from cell to
cell (it depends on the heading of the move), so the cost per expansion still grows slowly with
the open list.

**Stopping.** The searches run in slices (:func:`planner.astar.run_in_slices`): ``time_limit_s``
and ``should_stop`` are checked, and Ctrl-C answered, about every 0.05 s; a stopped search raises
:class:`planner.errors.SearchStopped`.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable

import numpy as np
from numba import njit

from planner.astar import FOUND, NO_PATH, RUNNING, check_stop_options, run_in_slices, trace_back
from planner.grid import step_lengths_m
from planner.pareto import dominates_kernel
from planner.problem import SearchOutput, SearchProblem

MODE_NORM = 0
MODE_PO = 1
MODE_MATLAB = 2

#: Exact comparison for :func:`planner.pareto.dominates_kernel` (a compile-time constant in numba).
_NO_TOL = np.zeros(8)


@njit(cache=True)
def pareto_front(crit: np.ndarray) -> np.ndarray:
    """Row indices of the non-dominated rows of ``crit`` (m, k), in ascending order."""
    m = crit.shape[0]
    front = np.empty(m, np.int64)
    nf = 0
    for i in range(m):
        dominated = False
        for t in range(nf):
            if dominates_kernel(crit[front[t]], crit[i], _NO_TOL):
                dominated = True
                break
        if dominated:
            continue
        w = 0
        for t in range(nf):
            if not dominates_kernel(crit[i], crit[front[t]], _NO_TOL):
                front[w] = front[t]
                w += 1
        front[w] = i
        nf = w + 1
    return np.sort(front[:nf])


@njit(cache=True)
def _argmin_normalised(crit: np.ndarray, rows: np.ndarray, order: np.ndarray) -> int:
    """Row (among ``rows``) with the smallest sum of criteria min-max normalised over ``rows``;
    ties to the smallest ``order``."""
    k = crit.shape[1]
    lo = np.full(k, np.inf)
    hi = np.full(k, -np.inf)
    for r in rows:
        for c in range(k):
            v = crit[r, c]
            if v < lo[c]:
                lo[c] = v
            if v > hi[c]:
                hi[c] = v
    best = -1
    best_score = np.inf
    for r in rows:
        score = 0.0
        for c in range(k):
            span = hi[c] - lo[c]
            if span > 0:
                score += (crit[r, c] - lo[c]) / span
        if score < best_score or (score == best_score and order[r] < order[best]):
            best = r
            best_score = score
    return best


@njit(cache=True)
def select(crit: np.ndarray, order: np.ndarray, mode: int) -> int:
    """Row of the open list that the given selection rule expands.

    Parameters
    ----------
    crit
        ``(m, k)`` criteria of the open nodes (column 0 is ``g``).
    order
        ``(m,)`` entry order of the open nodes (tie-break: smaller first).
    mode
        ``MODE_NORM`` (0), ``MODE_PO`` (1) or ``MODE_MATLAB`` (2).
    """
    m = crit.shape[0]
    if mode == MODE_NORM:
        return _argmin_normalised(crit, np.arange(m), order)
    front = pareto_front(crit)
    if front.shape[0] == 1:
        return front[0]
    if mode == MODE_PO:
        return _argmin_normalised(crit, front, order)
    best = front[0]
    for r in front:
        if crit[r, 0] < crit[best, 0] or (crit[r, 0] == crit[best, 0] and order[r] < order[best]):
            best = r
    return best


@njit(cache=True)
def _dom(cn: np.ndarray, a: int, b: int) -> bool:
    """Node ``a`` dominates node ``b`` on the criteria rows ``cn`` (:func:`planner.pareto.dominates`)."""
    return dominates_kernel(cn[a], cn[b], _NO_TOL)


@njit(cache=True)
def _front_add(front: np.ndarray, fpos: np.ndarray, fcount: int, v: int) -> int:
    front[fcount] = v
    fpos[v] = fcount
    return fcount + 1


@njit(cache=True)
def _front_del(front: np.ndarray, fpos: np.ndarray, fcount: int, v: int) -> int:
    p = fpos[v]
    last = front[fcount - 1]
    front[p] = last
    fpos[last] = p
    fpos[v] = -1
    return fcount - 1


@njit(cache=True)
def _front_insert(cn: np.ndarray, front: np.ndarray, fpos: np.ndarray, witness: np.ndarray,
                  fcount: int, x: int) -> int:
    """Insert open node ``x`` into the incrementally kept front (see :func:`paper_kernel`).

    One pass: if a front member dominates ``x``, no front member can be dominated by ``x`` (it
    would then be dominated by that member too), so removing the members ``x`` dominates while
    looking for one that dominates ``x`` never has to be undone.
    """
    t = 0
    while t < fcount:
        f = front[t]
        if _dom(cn, f, x):
            witness[x] = f
            return fcount
        if _dom(cn, x, f):
            fcount = _front_del(front, fpos, fcount, f)
            witness[f] = x
        else:
            t += 1
    witness[x] = -1
    return _front_add(front, fpos, fcount, x)


@njit(cache=True)
def _front_remove(cn: np.ndarray, front: np.ndarray, fpos: np.ndarray, witness: np.ndarray,
                  fcount: int, q: int, open_nodes: np.ndarray, m: int) -> int:
    """Take node ``q`` out of the front structure; re-check the nodes it was witness for."""
    if fpos[q] >= 0:
        fcount = _front_del(front, fpos, fcount, q)
    witness[q] = -1
    cands = np.empty(m, np.int64)
    sums = np.empty(m)
    nc = 0
    for t in range(m):
        y = open_nodes[t]
        if y != q and fpos[y] < 0 and witness[y] == q:
            cands[nc] = y
            sums[nc] = cn[y].sum()
            nc += 1
    if nc == 0:
        return fcount
    order = np.argsort(sums[:nc], kind="mergesort")
    for i in range(nc):
        y = cands[order[i]]
        dominated = False
        for t in range(fcount):
            f = front[t]
            if _dom(cn, f, y):
                witness[y] = f
                dominated = True
                break
        if not dominated:
            witness[y] = -1
            fcount = _front_add(front, fpos, fcount, y)
    return fcount


@njit(cache=True)
def reference_kernel(
    succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray, s_in: np.ndarray,
    use_solar: bool, start: int, goal: int, mode: int, incremental: bool = True,
) -> tuple[np.ndarray, int]:
    """The original kernel, kept as the reference the indexed kernel is tested against: Alg. 1
    with the chosen selection rule; returns ``(flat path, expansions)``. ``Theta(m)`` per
    expansion (``m`` open cells); the planner runs :class:`PaperSearch` instead.

    ``h`` and ``e`` are per-cell criteria, ``s_in[i, k]`` the solar criterion of the move from
    cell ``i`` in direction ``k``. With ``incremental`` (the default) the Pareto front of the
    open list is kept up to date as nodes enter and leave it instead of being recomputed at every
    expansion: every open node off the front keeps a *witness*, an open node that dominates it;
    when a node leaves the open list only the nodes it witnessed are re-checked (in ascending
    order of their criteria sum, so that no later one dominates an earlier one). The front, and
    so every selection, is the same as recomputing it from scratch (``incremental=False``, which
    calls :func:`select`); a test checks that both give the same paths.
    """
    n = succ.shape[0]
    ncrit = 4 if use_solar else 3
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    state = np.zeros(n, np.int8)  # 0 new, 1 open, 2 closed
    slot = np.full(n, -1, np.int64)  # position in open_nodes
    order_of = np.zeros(n, np.int64)  # entry order of each open node (tie-break)
    cn = np.zeros((n, ncrit))  # criteria of each node
    open_nodes = np.empty(n, np.int64)
    front = np.empty(n, np.int64)
    fpos = np.full(n, -1, np.int64)
    witness = np.full(n, -1, np.int64)
    fcount = 0
    keep_front = incremental and mode != MODE_NORM
    expansions = 0
    if start == goal:
        return np.array([start], np.int64), 0
    g[start] = 0.0
    cn[start, 1] = h[start]
    cn[start, 2] = e[start]
    open_nodes[0] = start
    slot[start] = 0
    state[start] = 1
    m = 1
    counter = 0
    if keep_front:
        fcount = _front_insert(cn, front, fpos, witness, fcount, start)
    found = False
    while m > 0:
        if keep_front:
            if fcount == 1:
                q = front[0]
            elif mode == MODE_PO:
                q = _argmin_normalised(cn, front[:fcount], order_of)
            else:
                q = front[0]
                for t in range(fcount):
                    v = front[t]
                    if cn[v, 0] < cn[q, 0] or (cn[v, 0] == cn[q, 0] and order_of[v] < order_of[q]):
                        q = v
        else:
            crit = np.empty((m, ncrit))
            order = np.empty(m, np.int64)
            for t in range(m):
                crit[t] = cn[open_nodes[t]]
                order[t] = order_of[open_nodes[t]]
            q = open_nodes[select(crit, order, mode)]
        # remove q from the open list (move the last entry into its slot)
        t = slot[q]
        m -= 1
        if t != m:
            last = open_nodes[m]
            open_nodes[t] = last
            slot[last] = t
        slot[q] = -1
        state[q] = 2
        if keep_front:
            fcount = _front_remove(cn, front, fpos, witness, fcount, q, open_nodes, m)
        expansions += 1
        for k in range(8):
            j = succ[q, k]
            if j < 0:
                continue
            if j == goal:
                parent[j] = q
                found = True
                break
            ng = g[q] + step[k]
            if state[j] != 0 and g[j] <= ng:
                continue  # lines 13-14: same cell open/closed with a cost no larger
            if state[j] == 1 and keep_front:
                fcount = _front_remove(cn, front, fpos, witness, fcount, j, open_nodes, m)
            g[j] = ng
            parent[j] = q
            cn[j, 0] = ng
            cn[j, 1] = h[j]
            cn[j, 2] = e[j]
            if use_solar:
                cn[j, 3] = s_in[q, k]
            if state[j] != 1:  # new, or closed and reopened (line 15)
                counter += 1
                order_of[j] = counter
                open_nodes[m] = j
                slot[j] = m
                state[j] = 1
                m += 1
            if keep_front:
                fcount = _front_insert(cn, front, fpos, witness, fcount, j)
        if found:
            break
    if not found:
        return np.empty(0, np.int64), expansions
    return trace_back(parent, start, goal), expansions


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
    w = np.zeros(k)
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
    coef = stack_b[-16:-8]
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


@njit(cache=True)
def _find_dominator(x: int, cn: np.ndarray, state: np.ndarray, omin: np.ndarray, rect: np.ndarray,
                    links: np.ndarray, width: int, k: int, stack_n: np.ndarray) -> int:
    """A member (``state == 1``; the front) whose criteria dominate those of ``x``, or -1
    (``omin``: the members' per-node lower bounds; subtrees whose lower corner is
    above ``x`` in some criterion cannot hold one). The 8 neighbours of ``x`` are tried first:
    on a grid they are the likeliest dominators (similar ``h`` and ``e``, often a smaller ``g``)."""
    height = state.shape[0] // width
    xr = x // width
    xc = x - xr * width
    for dr in range(-1, 2):
        r = xr + dr
        if r < 0 or r >= height:
            continue
        for dc in range(-1, 2):
            col = xc + dc
            if col < 0 or col >= width or (dr == 0 and dc == 0):
                continue
            u = r * width + col
            if state[u] == 1 and _dominates_row(cn, u, x, k):
                return u
    stack_n[0] = 0
    sp = 1
    while sp > 0:
        sp -= 1
        node = stack_n[sp]
        skip = False
        for c in range(k + 1):  # column k (g + h) prunes too: rounding is monotone
            if omin[node, c] > cn[x, c]:
                skip = True
                break
        if skip:
            continue
        left = links[node, 0]
        if left < 0:
            for r in range(rect[node, 0], rect[node, 1]):
                for col in range(rect[node, 2], rect[node, 3]):
                    u = r * width + col
                    if state[u] == 1 and _dominates_row(cn, u, x, k):
                        return u
            continue
        stack_n[sp] = links[node, 1]
        stack_n[sp + 1] = left
        sp += 2
    return -1


@njit(cache=True)
def _dominated_front(x: int, cn: np.ndarray, infront: np.ndarray, fmax: np.ndarray, rect: np.ndarray,
                     links: np.ndarray, width: int, k: int, stack_n: np.ndarray, out: np.ndarray) -> int:
    """Front cells dominated by ``x``, written to ``out``; returns their number (subtrees whose
    upper corner is below ``x`` in some criterion cannot hold one)."""
    count = 0
    stack_n[0] = 0
    sp = 1
    while sp > 0:
        sp -= 1
        node = stack_n[sp]
        skip = False
        for c in range(k + 1):  # column k (g + h) prunes too: rounding is monotone
            if fmax[node, c] < cn[x, c]:
                skip = True
                break
        if skip:
            continue
        left = links[node, 0]
        if left < 0:
            for r in range(rect[node, 0], rect[node, 1]):
                for col in range(rect[node, 2], rect[node, 3]):
                    u = r * width + col
                    if infront[u] == 1 and _dominates_row(cn, x, u, k):
                        out[count] = u
                        count += 1
            continue
        stack_n[sp] = links[node, 1]
        stack_n[sp + 1] = left
        sp += 2
    return count


@njit(cache=True, inline="always")
def _link(y: int, w: int, wl: np.ndarray) -> None:
    """Make ``w`` the witness of ``y``: ``wl[v] = (witness, head, next, prev)`` (doubly linked)."""
    wl[y, 0] = w
    h = wl[w, 1]
    wl[y, 2] = h
    wl[y, 3] = -1
    if h >= 0:
        wl[h, 3] = y
    wl[w, 1] = y


@njit(cache=True, inline="always")
def _unlink(y: int, wl: np.ndarray) -> None:
    """Take ``y`` out of its witness's list (if it has one)."""
    w = wl[y, 0]
    if w < 0:
        return
    p = wl[y, 3]
    nx = wl[y, 2]
    if p >= 0:
        wl[p, 2] = nx
    else:
        wl[w, 1] = nx
    if nx >= 0:
        wl[nx, 3] = p
    wl[y, 0] = -1


@njit(cache=True, inline="always")
def _lex_less(cn: np.ndarray, a: int, b: int, k: int) -> bool:
    """Criteria of ``a`` lexicographically before those of ``b`` (a dominator always is)."""
    for c in range(k):
        if cn[a, c] != cn[b, c]:
            return cn[a, c] < cn[b, c]
    return False


@njit(cache=True)
def _leave(q: int, keep_front: bool, cn: np.ndarray, state: np.ndarray, infront: np.ndarray,
           wl: np.ndarray, omin: np.ndarray, omax: np.ndarray, fmin: np.ndarray, fmax: np.ndarray,
           rect: np.ndarray, links: np.ndarray, leaf_of: np.ndarray, width: int, k: int,
           stack_n: np.ndarray, stack_b: np.ndarray, out: np.ndarray) -> None:
    """Open cell ``q`` leaves the open list (``state[q]`` becomes 0; the caller sets the final state).

    ``astar-norm`` keeps the open list's bounds; the front rules keep only the front's. The cells
    ``q`` witnessed are re-checked in lexicographic order of their criteria, each against the
    front: a cell dominated by some open cell is dominated by a front cell, and a witnessed cell
    that belongs to the new front and dominates another comes before it in that order, so it
    is already on the front when the other is checked. None of them can dominate a cell already
    on the front (``q`` would dominate it too).
    """
    state[q] = 0
    if not keep_front:
        _agg_remove(q, state, cn, omin, omax, rect, links, leaf_of, width, stack_b[128:144])
        return
    if infront[q] == 1:
        infront[q] = 0
        _agg_remove(q, infront, cn, fmin, fmax, rect, links, leaf_of, width, stack_b[128:144])
    else:
        _unlink(q, wl)
    cnt = 0
    y = wl[q, 1]
    wl[q, 1] = -1
    while y >= 0:  # collect, insertion-sorted lexicographically (the lists are short)
        nx = wl[y, 2]
        wl[y, 0] = -1
        i = cnt
        while i > 0 and _lex_less(cn, y, out[i - 1], k):
            out[i] = out[i - 1]
            i -= 1
        out[i] = y
        cnt += 1
        y = nx
    for i in range(cnt):
        y = out[i]
        d = _find_dominator(y, cn, infront, fmin, rect, links, width, k, stack_n)
        if d >= 0:
            _link(y, d, wl)
        else:
            infront[y] = 1
            _agg_add(y, cn, fmin, fmax, links, leaf_of)


@njit(cache=True)
def _enter(x: int, keep_front: bool, cn: np.ndarray, state: np.ndarray, infront: np.ndarray,
           wl: np.ndarray, omin: np.ndarray, omax: np.ndarray, fmin: np.ndarray, fmax: np.ndarray,
           rect: np.ndarray, links: np.ndarray, leaf_of: np.ndarray, width: int, k: int,
           stack_n: np.ndarray, stack_b: np.ndarray, out: np.ndarray) -> None:
    """Cell ``x`` (criteria set, not open) enters the open list, and the front unless a front
    cell dominates it; the front cells it dominates leave the front with ``x`` as witness."""
    state[x] = 1
    if not keep_front:
        _agg_add(x, cn, omin, omax, links, leaf_of)
        return
    d = _find_dominator(x, cn, infront, fmin, rect, links, width, k, stack_n)
    if d >= 0:
        _link(x, d, wl)
        return
    cnt = _dominated_front(x, cn, infront, fmax, rect, links, width, k, stack_n, out)
    for i in range(cnt):
        f = out[i]
        infront[f] = 0
        _agg_remove(f, infront, cn, fmin, fmax, rect, links, leaf_of, width, stack_b[128:144])
        _link(f, x, wl)
    infront[x] = 1
    _agg_add(x, cn, fmin, fmax, links, leaf_of)


@njit(cache=True)
def _paper_slice(
    succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray, s_in: np.ndarray,
    use_solar: bool, goal: int, mode: int, width: int, rect: np.ndarray, links: np.ndarray,
    leaf_of: np.ndarray, g: np.ndarray, parent: np.ndarray, state: np.ndarray, infront: np.ndarray,
    order_of: np.ndarray, cn: np.ndarray, wl: np.ndarray, omin: np.ndarray, omax: np.ndarray,
    fmin: np.ndarray, fmax: np.ndarray, stack_n: np.ndarray, stack_b: np.ndarray, out: np.ndarray,
    ints: np.ndarray, budget: int,
) -> int:
    """At most ``budget`` expansions of Alg. 1 (see :func:`paper_kernel`); returns a status.

    ``ints = [open count, entry counter, expansions]``.
    """
    k = cn.shape[1] - 1  # criteria; column k holds g + h for the bounds
    keep_front = mode != MODE_NORM
    m = ints[0]
    counter = ints[1]
    expansions = ints[2]
    status = NO_PATH
    seeds = np.empty(8, np.int64)
    nseeds = 0
    while m > 0:
        if budget <= 0:
            status = RUNNING
            break
        if keep_front:
            q = _select_indexed(cn, infront, order_of, fmin, fmax, rect, links, width, k, mode,
                                stack_n, stack_b, seeds, nseeds)
        else:
            q = _select_indexed(cn, state, order_of, omin, omax, rect, links, width, k, mode,
                                stack_n, stack_b, seeds, nseeds)
        nseeds = 0
        _leave(q, keep_front, cn, state, infront, wl, omin, omax, fmin, fmax, rect, links, leaf_of,
               width, k, stack_n, stack_b, out)
        state[q] = 2
        m -= 1
        expansions += 1
        budget -= 1
        found = False
        for d in range(8):
            j = succ[q, d]
            if j < 0:
                continue
            if j == goal:
                parent[j] = q
                found = True
                break
            ng = g[q] + step[d]
            sj = state[j]
            if sj != 0 and g[j] <= ng:
                continue  # lines 13-14: same cell open/closed with a cost no larger
            if sj == 1:
                _leave(j, keep_front, cn, state, infront, wl, omin, omax, fmin, fmax, rect, links,
                       leaf_of, width, k, stack_n, stack_b, out)
            else:  # new, or closed and reopened (line 15)
                counter += 1
                order_of[j] = counter
                m += 1
            g[j] = ng
            parent[j] = q
            cn[j, 0] = ng
            cn[j, 1] = h[j]
            cn[j, 2] = e[j]
            if use_solar:
                cn[j, 3] = s_in[q, d]
            cn[j, k] = ng + h[j]
            seeds[nseeds] = j
            nseeds += 1
            _enter(j, keep_front, cn, state, infront, wl, omin, omax, fmin, fmax, rect, links,
                   leaf_of, width, k, stack_n, stack_b, out)
        if found:
            status = FOUND
            break
    ints[0] = m
    ints[1] = counter
    ints[2] = expansions
    return status


@functools.lru_cache(maxsize=8)
def _tree(height: int, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The spatial tree of a grid shape (built once per shape)."""
    return build_tree(height, width)


class PaperSearch:
    """State of one run of Alg. 1 on the indexed kernel, advanced in bounded slices.

    Parameters are those of :func:`paper_kernel`; ``height`` defaults to ``n // width``.
    :meth:`advance` runs at most ``budget`` expansions; :attr:`status` says whether the search
    has finished (``FOUND``/``NO_PATH``) and :meth:`path` gives the result.
    """

    def __init__(self, succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray,
                 s_in: np.ndarray, use_solar: bool, start: int, goal: int, mode: int, width: int) -> None:
        n = succ.shape[0]
        self.width = int(width)
        height = n // self.width
        self.static = (np.ascontiguousarray(succ), np.ascontiguousarray(step, dtype=np.float64),
                       np.ascontiguousarray(h, dtype=np.float64), np.ascontiguousarray(e, dtype=np.float64),
                       np.ascontiguousarray(s_in, dtype=np.float64), bool(use_solar), int(goal), int(mode),
                       self.width)
        rect, links, leaf_of = _tree(height, self.width)
        k = 4 if use_solar else 3
        kk = k + 1  # column k: g + h (see _bound)
        nodes = rect.shape[0]
        self.start, self.goal = int(start), int(goal)
        self.g = np.empty(n)
        self.parent = np.empty(n, np.int64)
        self.state = np.zeros(n, np.int8)  # 0 new, 1 open, 2 closed
        self.infront = np.zeros(n, np.int8)
        self.order_of = np.empty(n, np.int64)
        self.cn = np.empty((n, kk))
        self.wl = np.full((n, 4), -1, np.int32)  # witness, head, next, prev
        keep_front = mode != MODE_NORM
        on = 1 if keep_front else nodes  # bounds of the open list (astar-norm) or of the front
        self.omin = np.full((on, kk), np.inf)
        self.omax = np.full((on, kk), -np.inf)
        fn = nodes if keep_front else 1
        self.fmin = np.full((fn, kk), np.inf)
        self.fmax = np.full((fn, kk), -np.inf)
        self.tree = (rect, links, leaf_of)
        self.stack_n = np.empty(256, np.int64)
        self.stack_b = np.empty(256)  # [0, 128) DFS stack, [128, 144) scratch, [240, 256) bound coefficients
        self.out = np.empty(n if keep_front else 1, np.int64)  # scratch list of cells
        self.ints = np.zeros(3, np.int64)
        self.status = RUNNING
        if self.start == self.goal:
            self.status = FOUND
            return
        self.g[start] = 0.0
        self.cn[start, 0] = 0.0
        self.cn[start, 1] = h[start]
        self.cn[start, 2] = e[start]
        if k == 4:
            self.cn[start, 3] = 0.0
        self.cn[start, k] = h[start]
        self.order_of[start] = 0
        _enter(self.start, keep_front, self.cn, self.state, self.infront, self.wl, self.omin, self.omax,
               self.fmin, self.fmax, rect, links, leaf_of, self.width, k, self.stack_n, self.stack_b, self.out)
        self.ints[0] = 1

    @property
    def expansions(self) -> int:
        """Expansions so far."""
        return int(self.ints[2])

    def advance(self, budget: int) -> tuple[bool, int]:
        """At most ``budget`` expansions; returns ``(finished, expansions so far)``."""
        if self.status == RUNNING:
            self.status = _paper_slice(
                *self.static, *self.tree, self.g, self.parent, self.state, self.infront, self.order_of,
                self.cn, self.wl, self.omin, self.omax, self.fmin, self.fmax, self.stack_n, self.stack_b,
                self.out, self.ints, int(budget))
        return self.status != RUNNING, self.expansions

    def path(self) -> np.ndarray:
        """Flat path of a finished search (empty when the goal is unreachable)."""
        if self.status != FOUND:
            return np.empty(0, np.int64)
        if self.start == self.goal:
            return np.array([self.start], np.int64)
        return trace_back(self.parent, self.start, self.goal)


def paper_kernel(
    succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray, s_in: np.ndarray,
    use_solar: bool, start: int, goal: int, mode: int, width: int | None = None,
) -> tuple[np.ndarray, int]:
    """Alg. 1 with the chosen selection rule on the indexed kernel, run to the end; returns
    ``(flat path, expansions)``, the same as :func:`reference_kernel` (``width`` defaults to a
    square grid)."""
    if width is None:
        width = int(round(math.sqrt(succ.shape[0])))
    run = PaperSearch(succ, step, h, e, s_in, use_solar, start, goal, mode, width)
    while not run.advance(1 << 40)[0]:
        pass
    return run.path(), run.expansions


@functools.cache
def _warm_up() -> None:
    """Compile (or load from the cache) the indexed kernel for the planner's argument types."""
    succ = np.full((4, 8), -1, np.int32)
    succ[0, 4], succ[1, 6] = 1, 3
    for solar in (False, True):
        for mode in (MODE_NORM, MODE_PO):
            paper_kernel(succ, np.ones(8), np.zeros(4), np.zeros(4), np.zeros((4, 8)), solar, 0, 3, mode, 2)


def criteria_layers(problem: SearchProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """The paper's per-cell ``h`` (metres), ``e`` (normalised) and per-move ``s`` criteria."""
    sc = problem.scenario
    cm = sc.costmap
    rows, cols = cm.shape
    yy, xx = np.mgrid[0:rows, 0:cols]
    h = np.hypot(yy - sc.goal[0], xx - sc.goal[1]).ravel() * cm.cell_size_m
    e = np.ascontiguousarray(cm.elevation_norm.ravel())
    use_solar = bool(sc.solar_criterion and problem.tables.incidence is not None)
    s_in = 1.0 - problem.tables.incidence if use_solar else np.zeros((rows * cols, 8))
    return h, e, np.ascontiguousarray(s_in), use_solar


def _run(problem: SearchProblem, mode: int, name: str, time_limit_s: float | None,
         should_stop: Callable[[], bool] | None) -> SearchOutput:
    check_stop_options(time_limit_s, should_stop)
    _warm_up()
    h, e, s_in, use_solar = criteria_layers(problem)
    step = step_lengths_m(problem.scenario.costmap.cell_size_m)
    t0 = time.perf_counter()
    run = PaperSearch(problem.tables.succ, step, h, e, s_in, use_solar, problem.start_index,
                      problem.goal_index, mode, problem.width)
    run_in_slices(run.advance, name, time_limit_s, should_stop)
    path = run.path()
    elapsed = time.perf_counter() - t0
    paths = [problem.cells(path)] if len(path) else []
    crit = ["g", "h", "e"] + (["s"] if use_solar else [])
    return SearchOutput(paths, run.expansions, elapsed, {"criteria": crit})


def search_norm(problem: SearchProblem, time_limit_s: float | None = None,
                should_stop: Callable[[], bool] | None = None) -> SearchOutput:
    """``astar-norm``: the paper's baseline (normalise over the whole open list).

    ``time_limit_s`` / ``should_stop``: see :func:`planner.astar.search`.
    """
    return _run(problem, MODE_NORM, "astar-norm", time_limit_s, should_stop)


def search_po(problem: SearchProblem, time_limit_s: float | None = None,
              should_stop: Callable[[], bool] | None = None) -> SearchOutput:
    """``astar-po``: the paper's A*-PO (normalise over the open list's Pareto front)."""
    return _run(problem, MODE_PO, "astar-po", time_limit_s, should_stop)


def search_po_matlab(problem: SearchProblem, time_limit_s: float | None = None,
                     should_stop: Callable[[], bool] | None = None) -> SearchOutput:
    """``astar-po-matlab``: ablation reproducing the author's MATLAB code (smallest g on the front)."""
    return _run(problem, MODE_MATLAB, "astar-po-matlab", time_limit_s, should_stop)
