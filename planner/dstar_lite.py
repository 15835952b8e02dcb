"""Incremental D* Lite: shortest paths that are repaired, not recomputed, as the rover learns the map.

This is the optimised D* Lite of Koenig & Likhachev (S. Koenig and M. Likhachev, "D* Lite",
AAAI 2002, Fig. 4): the search runs backwards from the goal, so ``g`` and ``rhs`` are
goal-distances and the rover's moving start only enters through the heuristic; a key modifier
``k_m`` keeps the keys already in the priority queue lower bounds after the start moves, so the
queue never has to be re-sorted.

Graph. The same 8-connected grid graph as :func:`planner.grid.neighbour_table` (and so
:mod:`planner.astar`): a move exists between two passable cells one step apart,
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

from planner.dstar_kernel import (
    DIAG,
    INF,
    UNIT,
    compute_kernel,
    extract_path,
    octile_units,
    update_cells_kernel,
    update_vertex,
)
from planner.errors import InputError
from planner.grid import NEIGHBOUR_OFFSETS, STEP_FACTORS, check_cell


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
        self._size = int(update_vertex(self._goal, 0, self._g, self._rhs, self._start, 0, w,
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
            self._km += int(octile_units(self._last, self._start, self._shape[1]))
            self._last = self._start
