"""Exact (or epsilon-approximate) Pareto set of paths: BOA* for two objectives, LTMOA* for more.

Both searches run on the grid graph of :class:`planner.objectives.MoveTables` (``succ[i, k]``
successor or -1; corner rule and slope limit already applied) with additive per-move objectives
chosen by name (:data:`planner.objectives.OBJECTIVE_NAMES`).

* **States**: cells when no objective depends on the heading of arrival (``length``, ``climb``,
  ``solar``); the heading lattice of :mod:`planner.lattice` (``(cell, arrival heading)``, one start
  and one goal state) when one does (``energy``, whose moves pay the turn into them), so a
  path's energy objective is its ``energy_j``. The kernels are the same: they run on any
  successor table with per-move cost tables.
* **Heuristics**: the exact per-objective cost-to-goal of every state from one backward Dijkstra
  per objective (``scipy.sparse.csgraph``); on the lattice, objectives without a turn term take
  the cell-level one (exact there too) and ``energy`` a Dijkstra over the lattice. They are
  consistent lower bounds, and states that cannot reach the goal are never generated.
* **Two objectives: BOA*** (Hernandez et al., ICAPS 2020). An open list ordered lexicographically
  by ``(f1, f2)`` (ties by creation order, so runs are deterministic), one ``g2_min`` per cell, and
  pruning of dominated labels when they are generated and again when they are popped: a label at
  ``s`` is dropped when ``g2 >= g2_min(s)`` or ``f2 >= g2_min(goal)``.
* **Three or more objectives: LTMOA*** (Hernandez et al., AIJ 2023, the lazy NAMOA*dr variant).
  The open list is ordered lexicographically by ``f``; since labels leave it in that order, a label
  at ``s`` is dominated by an expanded one iff its cost vector *without the first objective* is
  weakly dominated by the truncated front of ``s`` (the non-dominated truncated vectors expanded at
  ``s``). The goal's truncated front prunes with ``f``. With three objectives the truncated fronts
  are 2-D staircases (sorted arrays in one pool: a dominance check is a binary search); with four
  or more they are linked lists.
* **Open lists**: one array-based 4-ary heap of float rows for both searches, ordered
  lexicographically (BOA*: ``(f1, f2, id)``; LTMOA*: ``(f, id)``); labels grow by doubling.
* **Tolerance**: costs are float sums, so "no better" means "not smaller by more than ``tol[k]``"
  with ``tol = 1e-9 x max(1, largest move cost x (rows + cols))`` per objective
  (:func:`tolerances`); paths whose cost vectors agree within it count as one. The returned front
  is finally filtered with :func:`planner.pareto.nondominated_mask` under the same tolerance.
* **Epsilon**: with ``epsilon = E > 0`` a label is also dropped when a solution already found
  epsilon-dominates its ``f`` in every objective but the first (``sol[k] <= (1 + E) f[k]``); the
  result is then an epsilon-approximate front: every Pareto-optimal cost vector ``c`` has a
  returned path with cost ``<= c`` in the first objective and ``<= (1 + E) c`` in the others.
  Per-cell dominance stays exact, which keeps the guarantee from compounding along a path.
* **Memory bound**: more than ``max_labels`` labels raises :class:`planner.errors.FrontTooLarge`.
  By default the bound lets the label arrays take a quarter of the available memory
  (:func:`label_bytes` per label: 56 bytes for BOA*, 80 + 16 d for LTMOA* with d objectives).

Paths come one per distinct Pareto-optimal cost vector, sorted by the first objective (then the
others). ``time_s`` covers building the search graph (the heading lattice's tables), the
heuristics and the search, not the JIT compilation (kernels are
compiled with ``cache=True`` and warmed on a tiny grid before the clock starts).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.sparse as sp
from numba import njit
from scipy.sparse.csgraph import dijkstra

from planner.errors import FrontTooLarge, InputError
from planner.lattice import SearchGraph, search_graph
from planner.objectives import OBJECTIVE_NAMES, MoveTables, path_objectives
from planner.pareto import hypervolume, nondominated_mask, reference_point
from planner.problem import SearchOutput, SearchProblem

#: Share of the available memory the label arrays may take by default (growth by doubling can
#: briefly need 1.5 times that).
MEMORY_SHARE = 0.25
#: Upper bound of the default label bound, whatever the memory.
MAX_LABELS_CAP = 200_000_000
#: Relative tolerance of cost comparisons (see the module docstring).
REL_TOL = 1e-9
#: Default heuristic on the heading lattice (see :func:`search`).
HEURISTIC = "lattice"

_OK = 0
_TOO_MANY = 1


# ----------------------------------------------------------------------------- numba helpers


@njit(cache=True)
def _grow_f(a: np.ndarray, cap: int) -> np.ndarray:
    out = np.empty(cap, dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


@njit(cache=True, inline="always")
def _append(a, n, value):  # noqa: ANN001, ANN202
    """Append ``value`` at position ``n`` of ``a`` (doubling it when full); returns ``(a, n + 1)``."""
    if n == a.shape[0]:
        a = _grow_f(a, 2 * n)
    a[n] = value
    return a, n + 1


@njit(cache=True)
def _grow_f2(a: np.ndarray, cap: int) -> np.ndarray:
    out = np.empty((cap, a.shape[1]), dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


#: Arity of the open lists (a 4-ary heap is shallower and reads children from one row block).
_ARITY = 4
#: Columns of a BOA* open-list row: f1, f2, label id (tie-break), g1, g2, cell.
_ROW = 6


@njit(cache=True, inline="always")
def _row_less(h, a, b, nkey):  # noqa: ANN001, ANN202
    """Lexicographic order of open-list rows ``a`` and ``b`` over their first ``nkey`` columns."""
    for j in range(nkey):
        if h[a, j] != h[b, j]:
            return h[a, j] < h[b, j]
    return False


@njit(cache=True, inline="always")
def _row_copy(h, dst, src, ncol):  # noqa: ANN001, ANN202
    """Copy open-list row ``src`` to ``dst`` element by element (no slice views in the hot loop)."""
    for z in range(ncol):
        h[dst, z] = h[src, z]


@njit(cache=True, inline="always")
def _heap_pop(h, size, nkey, ncol):  # noqa: ANN001, ANN202
    """Drop row 0 of an ``_ARITY``-ary heap of ``size`` rows (the caller has read it); returns the new
    size. Rows are ordered by their first ``nkey`` of ``ncol`` columns; the last row of ``h`` is
    scratch. (Inlined, so constant ``nkey``/``ncol`` unroll the row loops.)"""
    size -= 1
    if size == 0:
        return size
    tmp = h.shape[0] - 1
    _row_copy(h, tmp, size, ncol)
    i = 0
    while True:
        c = _ARITY * i + 1
        if c >= size:
            break
        best = c
        for q in range(c + 1, min(c + _ARITY, size)):
            if _row_less(h, q, best, nkey):
                best = q
        if _row_less(h, best, tmp, nkey):
            _row_copy(h, i, best, ncol)
            i = best
        else:
            break
    _row_copy(h, i, tmp, ncol)
    return size


@njit(cache=True, inline="always")
def _heap_push(h, size, nkey, ncol):  # noqa: ANN001, ANN202
    """Add the row written into the scratch row (the last of ``h``) to the heap; returns the new size."""
    tmp = h.shape[0] - 1
    i = size
    while i > 0:
        p = (i - 1) // _ARITY
        if _row_less(h, tmp, p, nkey):
            _row_copy(h, i, p, ncol)
            i = p
        else:
            break
    _row_copy(h, i, tmp, ncol)
    return size + 1


@njit(cache=True)
def _boa_kernel(succ, c1, c2, h1, h2, start, goal, tol2, eps, max_labels):  # noqa: ANN001, ANN201
    """BOA*; returns (status, solution labels, label cell, label parent, expanded, generated).

    The open list is an array-based ``_ARITY``-ary heap of rows ``(f1, f2, id, g1, g2, cell)``; the
    row past the end is scratch. Labels keep only their cell and parent (for the paths).
    """
    cap = min(1024, max_labels)
    st = np.empty(cap, dtype=np.int32)
    par = np.empty(cap, dtype=np.int32)
    hp = np.empty((cap + 1, _ROW))
    n = succ.shape[0]
    g2min = np.full(n, np.inf)
    sols = np.empty(64, dtype=np.int32)
    nsol = 0
    st[0] = start
    par[0] = -1
    hp[0, 0] = h1[start]
    hp[0, 1] = h2[start]
    hp[0, 2] = 0.0
    hp[0, 3] = 0.0
    hp[0, 4] = 0.0
    hp[0, 5] = start
    hsize = 1
    nlab = 1
    expanded = 0
    one_eps = 1.0 + eps
    while hsize > 0:
        f2 = hp[0, 1]
        lab = int(hp[0, 2])
        g1 = hp[0, 3]
        g2 = hp[0, 4]
        s = int(hp[0, 5])
        hsize = _heap_pop(hp, hsize, 3, _ROW)
        # (1 + eps) f2 may overflow to inf for a huge eps: before the first solution g2min[goal]
        # is inf too, and inf >= inf must not prune (every label would go)
        if g2 + tol2 >= g2min[s] or (nsol > 0 and one_eps * f2 + tol2 >= g2min[goal]):
            continue
        g2min[s] = g2
        expanded += 1
        if s == goal:
            sols, nsol = _append(sols, nsol, lab)
            continue
        for k in range(8):
            t = succ[s, k]
            if t < 0:
                continue
            ht1 = h1[t]
            if ht1 == np.inf:
                continue
            ng2 = g2 + c2[s, k]
            if ng2 + tol2 >= g2min[t]:
                continue
            nf2 = ng2 + h2[t]
            if nsol > 0 and one_eps * nf2 + tol2 >= g2min[goal]:
                continue
            ng1 = g1 + c1[s, k]
            if nlab == cap:
                if cap >= max_labels:
                    return _TOO_MANY, sols[:nsol], st[:nlab], par[:nlab], expanded, nlab
                cap = min(2 * cap, max_labels)
                st = _grow_f(st, cap)
                par = _grow_f(par, cap)
                grown = np.empty((cap + 1, _ROW))
                grown[:hsize] = hp[:hsize]
                hp = grown
            st[nlab] = t
            par[nlab] = lab
            tmp = cap
            hp[tmp, 0] = ng1 + ht1
            hp[tmp, 1] = nf2
            hp[tmp, 2] = nlab
            hp[tmp, 3] = ng1
            hp[tmp, 4] = ng2
            hp[tmp, 5] = t
            hsize = _heap_push(hp, hsize, 3, _ROW)
            nlab += 1
    return _OK, sols[:nsol], st[:nlab], par[:nlab], expanded, nlab


@njit(cache=True)
def _truncated_dominated(head, nxt, vec, s, v, tol, scale):  # noqa: ANN001, ANN202
    """Whether ``v`` (truncated cost) is weakly dominated by the truncated front of cell ``s``.

    A front vector ``u`` weakly dominates ``v`` when ``u[j] <= scale * v[j] + tol[j]`` for all j.
    """
    node = head[s]
    m = v.shape[0]
    while node >= 0:
        ok = True
        for j in range(m):
            if vec[node, j] > scale * v[j] + tol[j]:
                ok = False
                break
        if ok:
            return True
        node = nxt[node]
    return False


@njit(cache=True)
def _list_insert(head, nxt, vec, npool, free, s, v):  # noqa: ANN001, ANN202
    """Insert ``v`` into cell ``s``'s linked-list front, unlinking the vectors it weakly dominates
    (exactly) onto the free list; returns ``(npool, free, nxt, vec)`` (the pool may grow)."""
    m = v.shape[0]
    prev = -1
    node = head[s]
    while node >= 0:
        after = nxt[node]
        gone = True
        for j in range(m):
            if v[j] > vec[node, j]:
                gone = False
                break
        if gone:
            if prev < 0:
                head[s] = after
            else:
                nxt[prev] = after
            nxt[node] = free
            free = node
        else:
            prev = node
        node = after
    if free >= 0:
        node = free
        free = nxt[free]
    else:
        if npool == nxt.shape[0]:
            nxt = _grow_f(nxt, 2 * npool)
            vec = _grow_f2(vec, 2 * npool)
        node = npool
        npool += 1
    for j in range(m):
        vec[node, j] = v[j]
    nxt[node] = head[s]
    head[s] = node
    return npool, free, nxt, vec


@njit(cache=True, inline="always")
def _stair_dominated(p0, p1, base, size, x0, x1):  # noqa: ANN001, ANN202
    """Whether a staircase block holds a vector ``u`` with ``u0 <= x0`` and ``u1 <= x1``.

    A staircase is a 2-D front sorted by the first coordinate (ascending, so the second is
    descending): the last entry with ``u0 <= x0`` has the smallest ``u1`` among those.
    """
    lo = 0
    hi = size
    while lo < hi:
        mid = (lo + hi) >> 1
        if p0[base + mid] <= x0:
            lo = mid + 1
        else:
            hi = mid
    return lo > 0 and p1[base + lo - 1] <= x1


@njit(cache=True)
def _stair_insert(p0, p1, fst, fsz, fcap, npool, s, v0, v1):  # noqa: ANN001, ANN202
    """Insert ``(v0, v1)`` (not dominated by the block) into cell ``s``'s staircase, dropping the
    entries it weakly dominates; blocks that outgrow their room move to the pool's end.

    Returns the (possibly reallocated) pool arrays and the pool's new fill.
    """
    base = fst[s]
    n = fsz[s]
    lo = 0
    hi = n
    while lo < hi:  # first entry with u0 >= v0
        mid = (lo + hi) >> 1
        if p0[base + mid] < v0:
            lo = mid + 1
        else:
            hi = mid
    q = lo
    while q < n and p1[base + q] >= v1:  # entries from lo on with u1 >= v1 are dominated
        q += 1
    if q > lo:  # overwrite the first dominated entry, close the gap
        p0[base + lo] = v0
        p1[base + lo] = v1
        gap = q - lo - 1
        if gap:
            for i in range(q, n):
                p0[base + i - gap] = p0[base + i]
                p1[base + i - gap] = p1[base + i]
        fsz[s] = n - gap
        return p0, p1, npool
    if n == fcap[s]:  # move the block to the end of the pool with twice the room
        cap = max(4, 2 * n)
        if npool + cap > p0.shape[0]:
            size = max(2 * p0.shape[0], npool + cap)
            p0 = _grow_f(p0, size)
            p1 = _grow_f(p1, size)
        for i in range(n):
            p0[npool + i] = p0[base + i]
            p1[npool + i] = p1[base + i]
        base = npool
        fst[s] = base
        fcap[s] = cap
        npool += cap
    for i in range(n, lo, -1):
        p0[base + i] = p0[base + i - 1]
        p1[base + i] = p1[base + i - 1]
    p0[base + lo] = v0
    p1[base + lo] = v1
    fsz[s] = n + 1
    return p0, p1, npool


@njit(cache=True)
def _ltmoa_kernel(succ, costs, heur, start, goal, tol, eps, max_labels):  # noqa: ANN001, ANN201
    """LTMOA*; ``costs`` is (d, n, 8), ``heur`` (d, n); returns like :func:`_boa_kernel`."""
    d = costs.shape[0]
    m = d - 1
    n = succ.shape[0]
    cap = min(1024, max_labels)
    st = np.empty(cap, dtype=np.int32)
    par = np.empty(cap, dtype=np.int32)
    lg = np.empty((cap, d))
    # heap rows: f[0..d-1], label id
    keys = np.empty((cap + 1, d + 1))
    hsize = 0
    # truncated fronts: linked lists in a pool
    head = np.full(n, -1, dtype=np.int64)
    nxt = np.empty(1024, dtype=np.int64)
    vec = np.empty((1024, m))
    npool = 0
    free = -1
    ttol = tol[1:].copy()
    # three objectives: the truncated fronts are 2-D staircases in one pool (binary search)
    stair = m == 2
    fst = np.zeros(n if stair else 1, dtype=np.int64)
    fsz = np.zeros(n if stair else 1, dtype=np.int64)
    fcap = np.zeros(n if stair else 1, dtype=np.int64)
    sp0 = np.empty(4096 if stair else 1)
    sp1 = np.empty(4096 if stair else 1)
    snpool = 0
    sols = np.empty(64, dtype=np.int32)
    nsol = 0
    st[0] = start
    par[0] = -1
    for j in range(d):
        lg[0, j] = 0.0
        keys[0, j] = heur[j, start]
    keys[0, d] = 0.0
    hsize = 1
    nlab = 1
    expanded = 0
    one_eps = 1.0 + eps
    tr = np.empty(m)
    ftr = np.empty(m)
    ng = np.empty(d)
    tmp = cap  # scratch row index in keys
    while hsize > 0:
        lab = int(keys[0, d])
        for j in range(m):
            ftr[j] = keys[0, j + 1]
        hsize = _heap_pop(keys, hsize, d + 1, d + 1)
        s = st[lab]
        for j in range(m):
            tr[j] = lg[lab, j + 1]
        if stair:
            if _stair_dominated(sp0, sp1, fst[s], fsz[s], tr[0] + ttol[0], tr[1] + ttol[1]):
                continue
            if _stair_dominated(sp0, sp1, fst[goal], fsz[goal], one_eps * ftr[0] + ttol[0],
                                one_eps * ftr[1] + ttol[1]):
                continue
            sp0, sp1, snpool = _stair_insert(sp0, sp1, fst, fsz, fcap, snpool, s, tr[0], tr[1])
        else:
            if _truncated_dominated(head, nxt, vec, s, tr, ttol, 1.0):
                continue
            if _truncated_dominated(head, nxt, vec, goal, ftr, ttol, one_eps):
                continue
            npool, free, nxt, vec = _list_insert(head, nxt, vec, npool, free, s, tr)
        expanded += 1
        if s == goal:
            sols, nsol = _append(sols, nsol, lab)
            continue
        for k in range(8):
            t = succ[s, k]
            if t < 0 or heur[0, t] == np.inf:
                continue
            for j in range(d):
                ng[j] = lg[lab, j] + costs[j, s, k]
            for j in range(m):
                tr[j] = ng[j + 1]
                ftr[j] = ng[j + 1] + heur[j + 1, t]
            if stair:
                if _stair_dominated(sp0, sp1, fst[t], fsz[t], tr[0] + ttol[0], tr[1] + ttol[1]):
                    continue
                if _stair_dominated(sp0, sp1, fst[goal], fsz[goal], one_eps * ftr[0] + ttol[0],
                                    one_eps * ftr[1] + ttol[1]):
                    continue
            else:
                if _truncated_dominated(head, nxt, vec, t, tr, ttol, 1.0):
                    continue
                if _truncated_dominated(head, nxt, vec, goal, ftr, ttol, one_eps):
                    continue
            if nlab == cap:
                if cap >= max_labels:
                    return _TOO_MANY, sols[:nsol], st[:nlab], par[:nlab], expanded, nlab
                newcap = min(2 * cap, max_labels)
                st = _grow_f(st, newcap)
                par = _grow_f(par, newcap)
                lg = _grow_f2(lg, newcap)
                nk = np.empty((newcap + 1, d + 1))
                nk[:hsize] = keys[:hsize]
                keys = nk
                cap = newcap
                tmp = cap
            st[nlab] = t
            par[nlab] = lab
            for j in range(d):
                lg[nlab, j] = ng[j]
                keys[tmp, j] = ng[j] + heur[j, t]
            keys[tmp, d] = nlab
            hsize = _heap_push(keys, hsize, d + 1, d + 1)
            nlab += 1
    return _OK, sols[:nsol], st[:nlab], par[:nlab], expanded, nlab


@njit(cache=True)
def _unwind(sols, st, par):  # noqa: ANN001, ANN202
    """Flat cell indices of each solution's path, concatenated, with offsets."""
    total = 0
    for i in range(sols.shape[0]):
        lab = sols[i]
        while lab >= 0:
            total += 1
            lab = par[lab]
    cells = np.empty(total, dtype=np.int64)
    offsets = np.empty(sols.shape[0] + 1, dtype=np.int64)
    pos = 0
    for i in range(sols.shape[0]):
        offsets[i] = pos
        lab = sols[i]
        length = 0
        while lab >= 0:
            length += 1
            lab = par[lab]
        lab = sols[i]
        j = pos + length - 1
        while lab >= 0:
            cells[j] = st[lab]
            j -= 1
            lab = par[lab]
        pos += length
    offsets[sols.shape[0]] = pos
    return cells, offsets


# ----------------------------------------------------------------------------- Python side


def backward_heuristics(succ: np.ndarray, costs: Sequence[np.ndarray], goal: int) -> np.ndarray:
    """Exact cost-to-goal of every cell for each objective (``inf`` where the goal is unreachable).

    One backward Dijkstra per objective over the graph of ``succ`` (zero-cost moves are edges:
    ``scipy.sparse.csgraph`` keeps explicit zeros of a sparse matrix).

    Returns
    -------
    numpy.ndarray
        ``(len(costs), n)`` float array.
    """
    n = succ.shape[0]
    src, k = np.nonzero(succ >= 0)
    tgt = succ[src, k]
    out = np.empty((len(costs), n))
    for j, c in enumerate(costs):
        graph = sp.csr_matrix((np.asarray(c, dtype=float)[src, k], (tgt, src)), shape=(n, n))
        out[j] = dijkstra(graph, directed=True, indices=goal)
    return out


def search_heuristics(graph: SearchGraph, tables: MoveTables, names: Sequence[str], lattice: bool = True
                      ) -> np.ndarray:
    """Exact cost-to-goal of every state of ``graph`` for each objective (``(len(names), S)``).

    On cells, :func:`backward_heuristics`. On the heading lattice, an objective without a turn
    term costs the same from every state of a cell, so its cell-level cost-to-goal is exact and
    is lifted; a heading objective gets a backward Dijkstra over the lattice (``lattice=True``)
    or the cell-level one, a lower bound (``lattice=False``). All are consistent.
    """
    if graph.lattice is None:
        return backward_heuristics(graph.succ, graph.costs, graph.goal)
    out = np.empty((len(names), graph.lattice.size))
    goal_cell = int(graph.cells_of(np.array([graph.goal]))[0])
    flat = [j for j, nm in enumerate(names) if not (lattice and tables.turn_table(nm) is not None)]
    if flat:
        cell = backward_heuristics(tables.succ, [tables.objective(names[j]) for j in flat], goal_cell)
        out[flat] = graph.lift(cell)
    turned = [j for j in range(len(names)) if j not in flat]
    if turned:
        out[turned] = backward_heuristics(graph.succ, [graph.costs[j] for j in turned], graph.goal)
    return out


def tolerances(costs: Sequence[np.ndarray], succ: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Absolute comparison tolerance of each objective: 1e-9 x max(1, max move cost x (rows + cols))."""
    ok = succ >= 0
    out = []
    for c in costs:
        biggest = float(np.abs(np.asarray(c)[ok]).max()) if ok.any() else 0.0
        out.append(REL_TOL * max(1.0, biggest * (shape[0] + shape[1])))
    return np.array(out)


def check_objectives(objectives: Sequence[str] | str, tables: MoveTables) -> tuple[str, ...]:
    """Validate objective names (at least two, distinct, known, supported by the scenario)."""
    names = tuple(o.strip() for o in objectives.split(",")) if isinstance(objectives, str) else tuple(objectives)
    for name in names:
        if name not in OBJECTIVE_NAMES:
            raise InputError(f"unknown objective {name!r} (choose from {', '.join(OBJECTIVE_NAMES)})")
    if len(names) < 2:
        raise InputError(
            f"pareto needs at least two objectives, got {', '.join(names) or 'none'} "
            "(for one objective use astar)"
        )
    if len(set(names)) != len(names):
        raise InputError(f"objectives must be distinct, got {', '.join(names)}")
    for name in names:
        tables.objective(name)  # raises InputError for solar without a sun
    return names


def label_bytes(d: int, boa: bool) -> int:
    """Bytes of search state per label: cell, parent, open-list row (and LTMOA*'s front entry, with
    room for the staircases' slack)."""
    return 8 + 8 * _ROW if boa else 8 + 8 * d + 8 * (d + 1) + 64


def default_max_labels(d: int, boa: bool) -> int:
    """Label bound that keeps the label arrays within :data:`MEMORY_SHARE` of the available memory."""
    from planner.costmap import available_memory_bytes

    return int(min(MAX_LABELS_CAP, MEMORY_SHARE * available_memory_bytes() // label_bytes(d, boa)))


_WARM = False


def _warm() -> None:
    """Compile (or load from the cache) every kernel on a 2x2 grid, outside any timing."""
    global _WARM
    if _WARM:
        return
    from planner.grid import neighbour_table

    succ = np.ascontiguousarray(neighbour_table(np.ones((2, 2), dtype=bool)), dtype=np.int32).copy()
    c = np.ones((4, 8))
    h = np.zeros(4)
    status, sols, st, par, _, _ = _boa_kernel(succ, c, c, h, h, 0, 3, 1e-9, 0.0, 100)
    _unwind(sols, st, par)
    _ltmoa_kernel(succ, np.ones((3, 4, 8)), np.zeros((3, 4)), 0, 3, np.full(3, 1e-9), 0.0, 100)
    _WARM = True


def search(
    problem: SearchProblem,
    objectives: Sequence[str] | str = ("length", "energy"),
    epsilon: float | None = None,
    max_labels: int | None = None,
    method: str = "auto",
    heading: bool | None = None,
    heuristic: str = HEURISTIC,
) -> SearchOutput:
    """The Pareto set of start-goal paths of ``problem`` for additive ``objectives``.

    Parameters
    ----------
    problem
        The prepared scenario (successor and move cost tables).
    objectives
        Two or more names from :data:`planner.objectives.OBJECTIVE_NAMES` (or a comma list).
    epsilon
        ``None`` or 0 for the exact front; ``E > 0`` for an epsilon-approximate one.
    max_labels
        Memory bound (default :func:`default_max_labels`); exceeding it raises
        :class:`planner.errors.FrontTooLarge`.
    method
        ``auto`` (BOA* for two objectives, LTMOA* otherwise), ``boa`` or ``ltmoa``.
    heading
        Search states: ``None`` (default) the heading lattice of :mod:`planner.lattice` when an
        objective depends on the heading of arrival (``energy``: turns included, so a path's
        energy objective is its ``energy_j``), cells otherwise; ``True`` the lattice always;
        ``False`` cells always (``energy`` is then the move-only energy, without turns).
    heuristic
        On the lattice: ``lattice`` (backward Dijkstra over the lattice: exact cost-to-goal with
        turns) or ``cell`` (the cell-level cost-to-goal, a looser lower bound that is cheaper to
        compute). Both are admissible and consistent.

    Returns
    -------
    SearchOutput
        One path per distinct Pareto-optimal cost vector, sorted by the first objective;
        ``expansions`` counts expanded labels; ``extra`` holds ``objectives``, ``exact``,
        ``epsilon``, ``method``, ``heading_lattice``, ``states``, ``labels_expanded``,
        ``labels_generated``, ``front_objectives``, ``hypervolume``, ``reference_point``,
        ``heuristic_time_s`` and ``graph_time_s``.
    """

    tables = problem.tables
    names = check_objectives(objectives, tables)
    eps = 0.0 if epsilon is None else float(epsilon)
    if not (np.isfinite(eps) and eps >= 0):
        raise InputError(f"epsilon must be a non-negative number, got {epsilon!r}")
    if method not in ("auto", "boa", "ltmoa"):
        raise InputError(f"unknown pareto method {method!r} (auto, boa, ltmoa)")
    if method == "boa" and len(names) != 2:
        raise InputError("BOA* takes exactly two objectives")
    if heuristic not in ("lattice", "cell"):
        raise InputError(f"unknown pareto heuristic {heuristic!r} (lattice, cell)")
    use_boa = method == "boa" or (method == "auto" and len(names) == 2)
    if max_labels is None:
        max_labels = default_max_labels(len(names), use_boa)
    if int(max_labels) < 1:
        raise InputError(f"max_labels must be positive, got {max_labels}")
    _warm()

    start, goal = problem.start_index, problem.goal_index
    t0 = time.perf_counter()
    graph = search_graph(tables, names, start, goal, heading)
    t_graph = time.perf_counter() - t0
    succ, costs = graph.succ, list(graph.costs)
    if any((c[succ >= 0] < 0).any() for c in costs):
        raise InputError("pareto needs non-negative move costs (switch regeneration off for energy)")
    shape = problem.scenario.costmap.shape
    tol = tolerances(costs, succ, shape)

    t1 = time.perf_counter()
    heur = search_heuristics(graph, tables, names, heuristic == "lattice")
    t_heur = time.perf_counter() - t1
    if not np.isfinite(heur[0, graph.start]):
        status, sols, st, par, expanded, generated = _OK, np.zeros(0, np.int32), None, None, 0, 0
    elif use_boa:
        status, sols, st, par, expanded, generated = _boa_kernel(
            succ, costs[0], costs[1], heur[0], heur[1], graph.start, graph.goal, tol[1], eps, int(max_labels)
        )
    else:
        status, sols, st, par, expanded, generated = _ltmoa_kernel(
            succ, np.stack(costs), np.ascontiguousarray(heur), graph.start, graph.goal, tol, eps, int(max_labels)
        )
    if status == _TOO_MANY:
        raise FrontTooLarge(
            f"the Pareto search passed its bound of {int(max_labels):,} labels ({len(sols)} front paths so far); "
            "try --epsilon 0.01 for an approximate front, or fewer objectives"
        )
    if len(sols):
        flat, offsets = _unwind(sols, st, par)
        flat = graph.cells_of(flat)
    else:
        flat, offsets = np.zeros(0, np.int64), np.zeros(1, np.int64)
    elapsed = time.perf_counter() - t0

    turns = graph.lattice is not None
    cells = [problem.cells(flat[offsets[i] : offsets[i + 1]]) for i in range(len(sols))]
    vectors = np.array([path_objectives(c, tables, names, problem.width, turns=turns) for c in cells])
    vectors = vectors.reshape(len(sols), len(names))
    keep = np.flatnonzero(nondominated_mask(vectors, tol)) if len(vectors) else np.zeros(0, np.int64)
    keep = keep[np.lexsort(vectors[keep].T[::-1])] if len(keep) else keep
    paths = [cells[i] for i in keep]
    front = vectors[keep]
    extra: dict[str, Any] = {
        "objectives": list(names),
        "exact": eps == 0.0,
        "epsilon": eps,
        "method": "BOA*" if use_boa else "LTMOA*",
        "heading_lattice": turns,
        "states": int(succ.shape[0]),
        "labels_expanded": int(expanded),
        "labels_generated": int(generated),
        "tolerance": [float(x) for x in tol],
        "heuristic_time_s": t_heur,
        "graph_time_s": t_graph,
        "front_objectives": [[float(x) for x in v] for v in front],
    }
    if len(front):
        ref = reference_point(front)
        extra["hypervolume"] = hypervolume(front, ref)
        extra["reference_point"] = [float(x) for x in ref]
    else:
        extra["hypervolume"] = 0.0
        extra["reference_point"] = None
    return SearchOutput(paths=paths, expansions=int(expanded), time_s=elapsed, extra=extra)
