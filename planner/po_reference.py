"""The paper's selection rules computed plainly (min-max normalisation over the open list or its front,
smallest sum): :func:`select`, :func:`pareto_front` and the whole-search ``reference_kernel`` that
the indexed kernel of :mod:`planner.astar_po` is tested against, choice for choice."""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.astar import FOUND, RUNNING, trace_back
from planner.pareto import dominates_kernel
from planner.readonly import readonly

MODE_NORM = 0
MODE_PO = 1
MODE_MATLAB = 2


#: :func:`successor`'s kind of a move that reaches no cell, or a cell it does not improve (lines
#: 13-14 of Alg. 1), and of the move onto the goal.
SKIP = -1
AT_GOAL = -2


@njit(cache=True, inline="always")
def successor(q: int, d: int, succ: np.ndarray, goal: int, gq: float, step: np.ndarray, state: np.ndarray,
              g: np.ndarray, parent: np.ndarray) -> tuple[int, float, int]:
    """Move ``d`` from the expanded cell ``q`` (cost ``gq``): ``(j, cost, kind)``, the cell, its cost
    through ``q`` and ``kind``: the cell's state (0 new, 1 open, 2 closed and to reopen) when the
    move improves it, else :data:`SKIP` or :data:`AT_GOAL` (the goal's parent is then ``q``)."""
    j = int(succ[q, d])
    if j < 0:
        return j, 0.0, SKIP
    if j == goal:
        parent[j] = q
        return j, 0.0, AT_GOAL
    ng = gq + step[d]
    sj = int(state[j])
    if sj != 0 and g[j] <= ng:
        return j, ng, SKIP
    return j, ng, sj


def kernel_arrays(succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray,
                  s_in: np.ndarray) -> tuple[np.ndarray, ...]:
    """The map's inputs of the paper's kernels in the one form they are compiled for: contiguous,
    ``float64`` costs, read-only (:mod:`planner.readonly`)."""
    return (readonly(succ), *(readonly(a, np.float64) for a in (step, h, e, s_in)))


class SlicedSearch:
    """What the kernels' search states share (:class:`planner.po_flat.FlatSearch`,
    :class:`planner.astar_po.PaperSearch`): bounded slices, the expansion count in ``ints[2]``, the
    path from the parent pointers. A subclass sets ``start``, ``goal``, ``parent``, ``ints`` and
    ``status`` and implements :meth:`_slice`."""

    start: int
    goal: int
    parent: np.ndarray
    ints: np.ndarray
    status: int

    def _slice(self, budget: int) -> int:
        """Run at most ``budget`` expansions of the kernel; return its status."""
        raise NotImplementedError

    @property
    def expansions(self) -> int:
        """Expansions so far."""
        return int(self.ints[2])

    def advance(self, budget: int) -> tuple[bool, int]:
        """At most ``budget`` expansions; returns ``(finished, expansions so far)``."""
        if self.status == RUNNING:
            self.status = self._slice(int(budget))
        return self.status != RUNNING, self.expansions

    def path(self) -> np.ndarray:
        """Flat path of a finished search (empty when the goal is unreachable)."""
        if self.status != FOUND:
            return np.empty(0, np.int64)
        if self.start == self.goal:
            return np.array([self.start], np.int64)
        return trace_back(self.parent, self.start, self.goal)

    def run_to_end(self) -> tuple[np.ndarray, int]:
        """The whole search at once: ``(flat path, expansions)``."""
        while not self.advance(1 << 40)[0]:
            pass
        return self.path(), self.expansions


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
            j, ng, kind = successor(q, k, succ, goal, g[q], step, state, g, parent)
            if kind == SKIP:
                continue
            if kind == AT_GOAL:
                found = True
                break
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
