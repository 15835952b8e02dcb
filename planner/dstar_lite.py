"""Incremental D* Lite: shortest paths that are repaired, not recomputed, as the rover learns the map.

This is the optimised D* Lite of Koenig & Likhachev (S. Koenig and M. Likhachev, "D* Lite",
AAAI 2002, Fig. 4): the search runs backwards from the goal, so ``g`` and ``rhs`` are
goal-distances and the rover's moving start only enters through the heuristic; a key modifier
``k_m`` keeps the keys already in the priority queue lower bounds after the start moves, so the
queue never has to be re-sorted.

Graph. The same 8-connected grid graph as :func:`planner.grid.neighbour_table` and
:func:`planner.astar.astar_kernel`: a move exists between two passable cells one step apart,
costs its step length (1 or sqrt(2) times the cell size), and is generated in the documented
neighbour order of :mod:`planner.grid`. The graph is undirected (the corner rule names the same
two side cells from either end), so predecessors and successors are the same moves.

Corner rule. Unless ``corner_cutting`` is set, a diagonal move whose two side cells are not both
passable does not exist. A cell therefore changes the cost of three kinds of edge: the edges that
start or end on it and the diagonals that pass its corner; every such edge joins two cells of
the 3 x 3 block around it. :meth:`DStarLite.update_cells` first writes every new passability
value, then recomputes ``rhs`` of each cell of those 3 x 3 blocks (the only vertices whose
outgoing edge costs changed) and updates them (``UpdateVertex``), which restores the invariant
``rhs(u) = min_s' c(u, s') + g(s')`` the paper's edge-by-edge update maintains. An impassable
cell has no moves in or out, so blocking the goal (or the rover's own cell) makes the goal
unreachable.

Heuristic. The octile distance from the current start (admissible and consistent for these step
costs, and it obeys the triangle inequality that the ``k_m`` argument needs).

Exact costs. ``g``, ``rhs``, keys and ``k_m`` are int64 fixed-point lengths in cells: a straight
move costs ``UNIT = 2**30``, a diagonal ``DIAG = round(sqrt(2) * UNIT)``. In floating point two
sums of the same steps added in different orders (``rhs`` of the start, built from the goal, and
``g + h`` of a cell on the way) can differ by one ulp, and a key test that the paper needs to be a
tie then stops the search early with a broken path. Integer sums are exact, and the rounding of
``DIAG`` cannot reorder two paths unless their numbers of diagonal moves differ by more than
about 29 000 (a grid far larger than any that fits in memory), so the paths found are shortest in
the true metric. Lengths are reported in metres from the moves of the path.

Priority queue. A binary heap with lazy deletion kept in four parallel arrays (``k1``, ``k2``,
cell, stamp). Each cell stores its current key, whether it is in the queue, and a stamp that is
bumped every time it is pushed; a heap entry is live only while its cell is in the queue and the
stamps agree, so "update key" is a push and "remove" clears the flag. Dead entries are dropped
when they reach the root; when the heap fills its fixed capacity (2 x cells + 16) the live
entries (at most one per cell) are compacted and re-heapified, so it never grows. Keys compare
lexicographically on ``(k1, k2)``, then on the smaller flat index, so runs are deterministic.

Moves of the start. :meth:`DStarLite.move_start` records the new start; ``k_m`` grows by
``h(s_last, s_start)`` and ``s_last`` becomes ``s_start`` right before the next batch of cell
changes or search, once per batch as in the paper's main loop (not once per step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from planner.errors import InputError
from planner.grid import NEIGHBOUR_OFFSETS, STEP_FACTORS, check_cell

#: Fixed-point costs: a straight move costs UNIT, a diagonal DIAG = round(sqrt(2) * UNIT).
UNIT = 1 << 30
DIAG = round(math.sqrt(2.0) * UNIT)
#: "Unreachable" in the integer cost arrays (far above any path cost, far below int64 overflow).
INF = 1 << 62


@dataclass(frozen=True)
class DStarResult:
    """Outcome of :meth:`DStarLite.compute`.

    Attributes
    ----------
    cells
        ``(N, 2)`` int64 path from the current start to the goal (``(0, 2)`` when not found).
    length_m
        Path length in metres (sum of the step lengths; ``inf`` when not found).
    expansions
        Vertices expanded by this call (the object's ``expansions`` is the running total).
    found
        Whether the goal is reachable from the current start in the current belief.
    """

    cells: np.ndarray
    length_m: float
    expansions: int
    found: bool


# --------------------------------------------------------------------------------------------
# Kernels. Cells are flat indices r * width + c; all state lives in the arrays passed in.
# --------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _h(a: int, b: int, width: int) -> int:
    """Octile distance between flat cells ``a`` and ``b`` in fixed-point units."""
    ar = a // width
    br = b // width
    dr = abs(ar - br)
    dc = abs((a - ar * width) - (b - br * width))
    if dr > dc:
        return (dr - dc) * UNIT + dc * DIAG
    return (dc - dr) * UNIT + dr * DIAG


@njit(cache=True, inline="always")
def _less(a1: int, a2: int, av: int, b1: int, b2: int, bv: int) -> bool:
    """Key order: smaller k1, then smaller k2, then smaller flat index."""
    if a1 != b1:
        return a1 < b1
    if a2 != b2:
        return a2 < b2
    return av < bv


@njit(cache=True, inline="always")
def _neighbour(
    u: int, k: int, passable: np.ndarray, height: int, width: int, offsets: np.ndarray, corner_cutting: bool
) -> int:
    """Cell reached from ``u`` by move ``k``, or -1 when that move does not exist (off the grid,
    either end impassable, or a diagonal past a blocked side cell without corner cutting)."""
    if not passable[u]:
        return -1
    dr = offsets[k, 0]
    dc = offsets[k, 1]
    ur = u // width
    r = ur + dr
    c = u - ur * width + dc
    if r < 0 or r >= height or c < 0 or c >= width:
        return -1
    v = r * width + c
    if not passable[v]:
        return -1
    if dr != 0 and dc != 0 and not corner_cutting:
        if not (passable[v - dc] and passable[v - dr * width]):
            return -1
    return v


@njit(cache=True, inline="always")
def _live(i: int, hv: np.ndarray, hs: np.ndarray, inq: np.ndarray, stamp: np.ndarray) -> bool:
    v = hv[i]
    return inq[v] and hs[i] == stamp[v]


@njit(cache=True)
def _sift_down(i: int, size: int, hk1: np.ndarray, hk2: np.ndarray, hv: np.ndarray, hs: np.ndarray) -> None:
    a1, a2, av, ast = hk1[i], hk2[i], hv[i], hs[i]
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and _less(hk1[c + 1], hk2[c + 1], hv[c + 1], hk1[c], hk2[c], hv[c]):
            c += 1
        if _less(hk1[c], hk2[c], hv[c], a1, a2, av):
            hk1[i], hk2[i], hv[i], hs[i] = hk1[c], hk2[c], hv[c], hs[c]
            i = c
        else:
            break
    hk1[i], hk2[i], hv[i], hs[i] = a1, a2, av, ast


@njit(cache=True)
def _compact(
    size: int, hk1: np.ndarray, hk2: np.ndarray, hv: np.ndarray, hs: np.ndarray, inq: np.ndarray,
    stamp: np.ndarray,
) -> int:
    """Drop dead entries and re-heapify; returns the new size (at most one entry per cell)."""
    j = 0
    for i in range(size):
        if _live(i, hv, hs, inq, stamp):
            hk1[j], hk2[j], hv[j], hs[j] = hk1[i], hk2[i], hv[i], hs[i]
            j += 1
    for i in range(j // 2 - 1, -1, -1):
        _sift_down(i, j, hk1, hk2, hv, hs)
    return j


@njit(cache=True)
def _push(
    v: int, k1: int, k2: int, size: int, hk1: np.ndarray, hk2: np.ndarray, hv: np.ndarray,
    hs: np.ndarray, inq: np.ndarray, stamp: np.ndarray, key1: np.ndarray, key2: np.ndarray,
) -> int:
    """Insert ``v`` with key ``(k1, k2)`` (any older entry of ``v`` dies); returns the new size."""
    stamp[v] += 1
    inq[v] = True
    key1[v] = k1
    key2[v] = k2
    if size == hk1.shape[0]:
        size = _compact(size, hk1, hk2, hv, hs, inq, stamp)
    i = size
    size += 1
    while i > 0:
        p = (i - 1) >> 1
        if _less(k1, k2, v, hk1[p], hk2[p], hv[p]):
            hk1[i], hk2[i], hv[i], hs[i] = hk1[p], hk2[p], hv[p], hs[p]
            i = p
        else:
            break
    hk1[i], hk2[i], hv[i], hs[i] = k1, k2, v, stamp[v]
    return size


@njit(cache=True)
def _clean_top(
    size: int, hk1: np.ndarray, hk2: np.ndarray, hv: np.ndarray, hs: np.ndarray, inq: np.ndarray,
    stamp: np.ndarray,
) -> int:
    """Pop dead entries off the root until it is live or the heap is empty; returns the size."""
    while size > 0 and not _live(0, hv, hs, inq, stamp):
        size -= 1
        if size > 0:
            hk1[0], hk2[0], hv[0], hs[0] = hk1[size], hk2[size], hv[size], hs[size]
            _sift_down(0, size, hk1, hk2, hv, hs)
    return size


@njit(cache=True)
def _update_vertex(
    u: int, size: int, g: np.ndarray, rhs: np.ndarray, start: int, km: int, width: int,
    hk1: np.ndarray, hk2: np.ndarray, hv: np.ndarray, hs: np.ndarray, inq: np.ndarray, stamp: np.ndarray,
    key1: np.ndarray, key2: np.ndarray,
) -> int:
    """The paper's UpdateVertex: queue ``u`` with its key iff it is locally inconsistent."""
    if g[u] != rhs[u]:
        m = min(g[u], rhs[u])
        k1 = m + _h(start, u, width) + km
        if inq[u] and key1[u] == k1 and key2[u] == m:
            return size
        return _push(u, k1, m, size, hk1, hk2, hv, hs, inq, stamp, key1, key2)
    inq[u] = False
    return size


@njit(cache=True)
def _best_rhs(
    u: int, g: np.ndarray, passable: np.ndarray, height: int, width: int, offsets: np.ndarray,
    step: np.ndarray, corner_cutting: bool,
) -> int:
    """``min over moves u -> s' of c(u, s') + g(s')``."""
    best = INF
    for k in range(8):
        v = _neighbour(u, k, passable, height, width, offsets, corner_cutting)
        if v >= 0:
            c = step[k] + g[v]
            if c < best:
                best = c
    return best


@njit(cache=True)
def compute_kernel(
    passable: np.ndarray, height: int, width: int, offsets: np.ndarray, step: np.ndarray,
    corner_cutting: bool, start: int, goal: int, km: int, size: int, g: np.ndarray, rhs: np.ndarray,
    key1: np.ndarray, key2: np.ndarray, inq: np.ndarray, stamp: np.ndarray,
    hk1: np.ndarray, hk2: np.ndarray, hv: np.ndarray, hs: np.ndarray,
) -> tuple[int, int]:
    """The paper's ComputeShortestPath (optimised version); returns (heap size, expansions)."""
    expansions = 0
    while True:
        size = _clean_top(size, hk1, hk2, hv, hs, inq, stamp)
        ms = min(g[start], rhs[start])
        if size == 0:
            break
        t1, t2, u = hk1[0], hk2[0], hv[0]
        if not (_less(t1, t2, 0, ms + km, ms, 0) or rhs[start] > g[start]):  # strict on (k1, k2)
            break
        m = min(g[u], rhs[u])
        n1 = m + _h(start, u, width) + km
        if _less(t1, t2, 0, n1, m, 0):  # key went up since it was queued (k_m or start moved)
            size = _push(u, n1, m, size, hk1, hk2, hv, hs, inq, stamp, key1, key2)
            continue
        expansions += 1
        if g[u] > rhs[u]:  # overconsistent: settle u and relax its predecessors
            g[u] = rhs[u]
            inq[u] = False
            gu = g[u]
            for k in range(8):
                s = _neighbour(u, k, passable, height, width, offsets, corner_cutting)
                if s >= 0 and s != goal:
                    c = step[k] + gu
                    if c < rhs[s]:
                        rhs[s] = c
                        size = _update_vertex(s, size, g, rhs, start, km, width,
                                              hk1, hk2, hv, hs, inq, stamp, key1, key2)
        else:  # underconsistent: raise u and repair whoever depended on it
            g_old = g[u]
            g[u] = INF
            for k in range(8):
                s = _neighbour(u, k, passable, height, width, offsets, corner_cutting)
                if s >= 0 and s != goal and rhs[s] == step[k] + g_old:
                    rhs[s] = _best_rhs(s, g, passable, height, width, offsets, step, corner_cutting)
                    size = _update_vertex(s, size, g, rhs, start, km, width,
                                          hk1, hk2, hv, hs, inq, stamp, key1, key2)
            # rhs(u) does not depend on g(u) (no self-moves): only its queue state changes.
            size = _update_vertex(u, size, g, rhs, start, km, width,
                                  hk1, hk2, hv, hs, inq, stamp, key1, key2)
    return size, expansions


@njit(cache=True)
def update_cells_kernel(
    flat_cells: np.ndarray, values: np.ndarray, passable: np.ndarray, height: int, width: int,
    offsets: np.ndarray, step: np.ndarray, corner_cutting: bool, start: int, goal: int, km: int, size: int,
    mark: np.ndarray, g: np.ndarray, rhs: np.ndarray, key1: np.ndarray,
    key2: np.ndarray, inq: np.ndarray, stamp: np.ndarray, hk1: np.ndarray, hk2: np.ndarray,
    hv: np.ndarray, hs: np.ndarray,
) -> tuple[int, int]:
    """Write new passability values, then update every vertex whose outgoing edges may have
    changed (the 3 x 3 block around each changed cell); returns (heap size, cells changed)."""
    affected = np.empty(9 * flat_cells.shape[0], np.int64)
    count = 0
    changed = 0
    for i in range(flat_cells.shape[0]):
        x = flat_cells[i]
        if passable[x] == values[i]:
            continue
        passable[x] = values[i]
        changed += 1
        xr = x // width
        xc = x - xr * width
        for r in range(max(xr - 1, 0), min(xr + 2, height)):
            for c in range(max(xc - 1, 0), min(xc + 2, width)):
                j = r * width + c
                if not mark[j]:
                    mark[j] = True
                    affected[count] = j
                    count += 1
    for i in range(count):
        u = affected[i]
        mark[u] = False
        if u != goal:
            rhs[u] = _best_rhs(u, g, passable, height, width, offsets, step, corner_cutting)
            size = _update_vertex(u, size, g, rhs, start, km, width,
                                  hk1, hk2, hv, hs, inq, stamp, key1, key2)
    return size, changed


@njit(cache=True)
def extract_path(
    passable: np.ndarray, height: int, width: int, offsets: np.ndarray, step: np.ndarray,
    corner_cutting: bool, start: int, goal: int, g: np.ndarray, rhs: np.ndarray,
) -> tuple[np.ndarray, int]:
    """Follow ``argmin c(s, s') + g(s')`` from the start (first in neighbour order on ties);
    returns (flat path, diagonal moves), an empty path when the goal is unreachable."""
    n = passable.shape[0]
    empty = np.empty(0, np.int64)
    if not passable[start] or not passable[goal] or (start != goal and rhs[start] == INF):
        return empty, 0
    path = np.empty(n, np.int64)
    path[0] = start
    diagonals = 0
    cur = start
    size = 1
    while cur != goal:
        best = INF
        nxt = -1
        kbest = -1
        for k in range(8):
            v = _neighbour(cur, k, passable, height, width, offsets, corner_cutting)
            if v >= 0:
                c = step[k] + g[v]
                if c < best:
                    best = c
                    nxt = v
                    kbest = k
        if nxt < 0 or size == n:  # cannot happen after compute_kernel; guard against a loop
            return empty, 0
        if step[kbest] != UNIT:
            diagonals += 1
        path[size] = nxt
        size += 1
        cur = nxt
    return path[:size].copy(), diagonals


# --------------------------------------------------------------------------------------------
# Python wrapper
# --------------------------------------------------------------------------------------------


class DStarLite:
    """Incremental D* Lite planner on an 8-connected grid belief (see the module docstring).

    Parameters
    ----------
    passable
        Boolean ``(rows, cols)`` belief of traversable cells (copied).
    cell_size_m
        Cell edge length in metres (> 0).
    goal, start
        Cells ``(row, col)``.
    corner_cutting
        Allow a diagonal move past a blocked side cell (same rule as
        :func:`planner.grid.neighbour_table`).

    Attributes
    ----------
    expansions
        Vertices expanded over the planner's life (all :meth:`compute` calls).

    Examples
    --------
    >>> import numpy as np
    >>> d = DStarLite(np.ones((3, 3), bool), 1.0, goal=(2, 2), start=(0, 0))
    >>> d.compute().cells.tolist()
    [[0, 0], [1, 1], [2, 2]]
    """

    def __init__(
        self, passable: np.ndarray, cell_size_m: float, goal: tuple[int, int], start: tuple[int, int],
        corner_cutting: bool = False,
    ) -> None:
        mask = np.asarray(passable)
        if mask.ndim != 2 or mask.shape[0] < 1 or mask.shape[1] < 1:
            raise InputError(f"passable must be a non-empty 2-D mask, got shape {mask.shape}")
        if isinstance(cell_size_m, bool) or not isinstance(cell_size_m, int | float) \
                or not math.isfinite(cell_size_m) or cell_size_m <= 0:
            raise InputError(f"cell size must be a positive number of metres, got {cell_size_m!r}")
        self._shape = (int(mask.shape[0]), int(mask.shape[1]))
        self._cell = float(cell_size_m)
        self._corner = bool(corner_cutting)
        gr, gc = check_cell("goal", goal, self._shape)
        sr, sc = check_cell("start", start, self._shape)
        w = self._shape[1]
        n = self._shape[0] * w
        self._goal = gr * w + gc
        self._start = sr * w + sc
        self._last = self._start
        self._km = 0  # fixed-point units
        self._passable = mask.astype(np.bool_).ravel().copy()
        self._step = np.where(STEP_FACTORS == 1.0, UNIT, DIAG).astype(np.int64)
        self._g = np.full(n, INF, np.int64)
        self._rhs = np.full(n, INF, np.int64)
        self._key1 = np.full(n, INF, np.int64)
        self._key2 = np.full(n, INF, np.int64)
        self._inq = np.zeros(n, np.bool_)
        self._stamp = np.zeros(n, np.int64)
        self._mark = np.zeros(n, np.bool_)
        cap = 2 * n + 16
        self._hk1 = np.empty(cap, np.int64)
        self._hk2 = np.empty(cap, np.int64)
        self._hv = np.empty(cap, np.int64)
        self._hs = np.empty(cap, np.int64)
        self._rhs[self._goal] = 0
        self._size = int(_update_vertex(self._goal, 0, self._g, self._rhs, self._start, 0, w,
                                        *self._heap(), self._inq, self._stamp, self._key1, self._key2))
        self.expansions = 0

    # -- read-only views ------------------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(rows, cols)``."""
        return self._shape

    @property
    def start(self) -> tuple[int, int]:
        """Current start cell (the rover)."""
        return divmod(self._start, self._shape[1])

    @property
    def goal(self) -> tuple[int, int]:
        """Goal cell."""
        return divmod(self._goal, self._shape[1])

    @property
    def km(self) -> float:
        """Key modifier ``k_m`` (metres): the heuristic distance the start has moved, summed."""
        return self._km / UNIT * self._cell

    @property
    def passable(self) -> np.ndarray:
        """Copy of the current ``(rows, cols)`` belief."""
        return self._passable.reshape(self._shape).copy()

    # -- operations -----------------------------------------------------------------------------

    def move_start(self, cell: tuple[int, int]) -> None:
        """The rover moved to ``cell``; ``k_m`` grows by ``h(s_last, s_start)`` before the next
        :meth:`update_cells` or :meth:`compute` (once per batch, as in the paper).

        Raises
        ------
        InputError
            If ``cell`` is outside the grid.
        """
        r, c = check_cell("start", cell, self._shape)
        self._start = r * self._shape[1] + c

    def update_cells(self, cells: np.ndarray, passable_values: np.ndarray | bool) -> int:
        """Change the belief of some cells and update the affected vertices (no search yet).

        Parameters
        ----------
        cells
            ``(m, 2)`` integer ``(row, col)`` cells (one ``(row, col)`` pair is accepted too).
        passable_values
            New passability, one per cell or a single value for all of them.

        Returns
        -------
        int
            How many cells actually changed.

        Raises
        ------
        InputError
            If a cell is outside the grid or the values do not match the cells.
        """
        arr = np.asarray(cells)
        if arr.size == 0:
            return 0
        arr = arr.reshape(-1, 2) if arr.ndim == 1 else arr
        if arr.ndim != 2 or arr.shape[1] != 2 or not np.issubdtype(arr.dtype, np.integer):
            raise InputError(f"cells must be an (m, 2) integer array of (row, col), got shape {arr.shape}")
        rows, cols = self._shape
        bad = (arr[:, 0] < 0) | (arr[:, 0] >= rows) | (arr[:, 1] < 0) | (arr[:, 1] >= cols)
        if bad.any():
            r, c = arr[np.argmax(bad)]
            raise InputError(f"cell ({r}, {c}) is outside the {rows}x{cols} grid")
        values = np.asarray(passable_values, dtype=np.bool_)
        if values.ndim == 0:
            values = np.full(len(arr), bool(values))
        if values.shape != (len(arr),):
            raise InputError(f"{values.shape[0] if values.ndim else 1} value(s) for {len(arr)} cell(s)")
        self._sync_start()
        flat = arr[:, 0].astype(np.int64) * cols + arr[:, 1].astype(np.int64)
        size, changed = update_cells_kernel(
            flat, values, self._passable, rows, cols, NEIGHBOUR_OFFSETS, self._step, self._corner,
            self._start, self._goal, self._km, self._size, self._mark, self._g, self._rhs, self._key1,
            self._key2, self._inq, self._stamp, *self._heap())
        self._size = int(size)
        return int(changed)

    def compute(self) -> DStarResult:
        """Repair the shortest path from the current start to the goal (ComputeShortestPath).

        Returns
        -------
        DStarResult
            ``found`` is False (empty ``cells``, infinite length) when the goal is unreachable,
            including when the start or the goal cell is impassable.
        """
        self._sync_start()
        rows, cols = self._shape
        size, exp = compute_kernel(
            self._passable, rows, cols, NEIGHBOUR_OFFSETS, self._step, self._corner,
            self._start, self._goal, self._km, self._size, self._g, self._rhs, self._key1, self._key2,
            self._inq, self._stamp, *self._heap())
        self._size = int(size)
        self.expansions += int(exp)
        path, diagonals = extract_path(self._passable, rows, cols, NEIGHBOUR_OFFSETS, self._step, self._corner,
                                    self._start, self._goal, self._g, self._rhs)
        cells = np.stack([path // cols, path % cols], axis=1).astype(np.int64)
        found = bool(len(path))
        straight = len(path) - 1 - int(diagonals)
        length = (straight + math.sqrt(2.0) * int(diagonals)) * self._cell if found else math.inf
        return DStarResult(cells, length, int(exp), found)

    # -- internals ------------------------------------------------------------------------------

    def _heap(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self._hk1, self._hk2, self._hv, self._hs

    def _sync_start(self) -> None:
        """``k_m += h(s_last, s_start); s_last = s_start`` (paper, Fig. 4, lines 29-30)."""
        if self._start != self._last:
            self._km += int(_h(self._last, self._start, self._shape[1]))
            self._last = self._start
