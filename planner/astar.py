"""Textbook A* (``astar``): distance only, exact shortest path, goal test at expansion.

``f = g + h`` with ``h`` the octile distance to the goal (the exact 8-connected distance on an
empty grid: consistent, and tighter than straight-line distance). Ties on ``f`` go to the larger
``g`` (the node nearer the goal; ``g`` compared to about 2^-(52 - b) relative, ``b`` the bits of a
cell index), then to the larger flat index ``row * W + col``; successors are generated in the
documented neighbour order of :mod:`planner.grid`. Stale heap entries are skipped lazily: with a
consistent heuristic a cell's best entry comes out no later than its stale ones (it has the smaller
``f``, or, when both round to the same ``f``, it is the stale one that may come first), so a cell is
expanded once, with its current ``g`` read from its record, and later entries of a closed cell are
skipped.

Speed (the kernel runs at C++ speed; see ``benchmarks/bench_astar.py``):

* **No map-sized work per call.** A :class:`AStarWorkspace` per prepared problem (cached, weakly
  keyed on the problem) holds the per-cell records and the heap. A cell's ``(g, stamp)`` record
  is valid only when its stamp belongs to the current call (``stamp == open`` or ``closed``, two
  values per call), so nothing is cleared between calls: the first call allocates, later calls
  on the same map touch only the cells they reach.
* **One move mask per cell** (:func:`planner.grid.successor_mask` of the problem's successor
  table): bit ``k`` is set when move ``k`` stays on the grid, ends on a passable cell
  and obeys the corner rule, so a successor costs one bit test and one add of a flat offset.
* ``(g, stamp)`` of a cell share one 16-byte record (one cache line per neighbour visit); a heap
  entry is two integers, the bits of ``f`` and a key holding the bits of ``g`` with the cell index
  in its low bits (non-negative doubles order as their bits do, so two integer comparisons order
  the entries); branch-free comparisons, bottom-up pops, and the best successor of each expansion
  held outside the heap (see :func:`_astar_slice`). The slice is compiled without numba's
  reference counting (it allocates nothing).

**Interruptible.** The search runs in bounded slices (:func:`run_in_slices`): between slices
(about 0.05 s of work each) Python handles Ctrl-C (``KeyboardInterrupt`` propagates) and checks
``time_limit_s`` and ``should_stop()``, raising :class:`planner.errors.SearchStopped`.
"""

from __future__ import annotations

import functools
import math
import threading
import time
import weakref
from collections.abc import Callable

import numpy as np
from numba import njit

from planner.bits import float_bits
from planner.errors import InputError, SearchStopped
from planner.grid import NEIGHBOUR_OFFSETS, step_lengths_m, successor_mask
from planner.problem import SearchOutput, SearchProblem

SQRT2_M1 = math.sqrt(2.0) - 1.0

#: Wall time one slice of a search aims at; Ctrl-C, ``time_limit_s`` and ``should_stop`` are
#: answered between slices.
SLICE_TARGET_S = 0.05

DR = np.array([-1, -1, -1, 0, 0, 1, 1, 1], np.int64)  # NEIGHBOUR_OFFSETS as compile-time constants
DC = np.array([-1, 0, 1, -1, 1, -1, 0, 1], np.int64)

#: Kernel status codes of one slice.
RUNNING, FOUND, NO_PATH, GROW = 0, 1, 2, 3


def check_stop_options(time_limit_s: float | None, should_stop: Callable[[], bool] | None) -> None:
    """Validate the stop options every single-path search takes."""
    if time_limit_s is not None:
        ok = isinstance(time_limit_s, int | float) and not isinstance(time_limit_s, bool)
        if not (ok and math.isfinite(time_limit_s) and time_limit_s > 0):
            raise InputError(f"time limit must be a positive number of seconds, got {time_limit_s!r}")
    if should_stop is not None and not callable(should_stop):
        raise InputError(f"should_stop must be callable, got {should_stop!r}")


def run_in_slices(
    step: Callable[[int], tuple[bool, int]], algorithm: str, time_limit_s: float | None = None,
    should_stop: Callable[[], bool] | None = None, first_budget: int = 4096,
) -> float:
    """Drive a search kernel in bounded slices; return its wall time in seconds.

    ``step(budget)`` runs at most ``budget`` expansions and returns ``(finished, expansions so
    far)``. The budget adapts so that a slice takes about :data:`SLICE_TARGET_S`. Between slices
    a pending ``KeyboardInterrupt`` (Ctrl-C) propagates, and the search stops with
    :class:`~planner.errors.SearchStopped` when ``time_limit_s`` has passed or ``should_stop()``
    returns true. The caller's state stays consistent: a stopped search simply has no result.
    """
    t0 = time.perf_counter()
    budget = max(1, int(first_budget))
    while True:
        ts = time.perf_counter()
        finished, expansions = step(budget)
        now = time.perf_counter()
        if finished:
            return now - t0
        dt = now - ts
        if dt < SLICE_TARGET_S / 2:
            budget = min(budget * 2, 1 << 40)
        elif dt > 2 * SLICE_TARGET_S:
            budget = max(16, budget // 2)
        elapsed = now - t0
        if time_limit_s is not None and elapsed >= time_limit_s:
            raise SearchStopped(f"{algorithm}: time limit of {time_limit_s:g} s reached after "
                                f"{expansions} expansions", "time limit", expansions, elapsed)
        if should_stop is not None and should_stop():
            raise SearchStopped(f"{algorithm}: stopped after {expansions} expansions ({elapsed:.3f} s)",
                                "stopped", expansions, elapsed)


def index_mask(cells: int) -> int:
    """Mask of the low bits of a heap key that hold a cell index (``cells`` cells)."""
    return (1 << max(1, int(cells - 1).bit_length())) - 1


@njit(cache=True, inline="always")
def _octile(r: int, c: int, gr: int, gc: int, cell: float, diag_m1: float) -> float:
    """Octile distance ``cell * (max + (d - 1) * min)``, ``d`` the diagonal/straight cost ratio."""
    dr = abs(r - gr)
    dc = abs(c - gc)
    if dr > dc:
        return cell * (dr + diag_m1 * dc)
    return cell * (dc + diag_m1 * dr)


@njit(cache=True)
def trace_back(parent: np.ndarray, start: int, goal: int) -> np.ndarray:
    """Flat path from ``start`` to ``goal`` following one parent pointer per cell back from the goal."""
    length = 1
    v = goal
    while v != start:
        v = parent[v]
        length += 1
    path = np.empty(length, np.int64)
    v = goal
    for i in range(length - 1, -1, -1):
        path[i] = v
        v = parent[v]
    return path


@njit(cache=True, inline="always")
def _before(fa: int, ka: int, fb: int, kb: int) -> bool:
    """Heap order: smaller ``f``, then larger key (larger ``g``, then larger cell); branch-free (the
    outcome is data-dependent, so a mispredicted branch costs more than both comparisons)."""
    return (fa < fb) | ((fa == fb) & (ka > kb))


@njit(cache=True, inline="always")
def _sift_up(heap: np.ndarray, i: int, f: int, k: int) -> None:
    """Place ``(f, k)`` at the hole ``i`` or above it, moving larger parents down."""
    while i > 0:
        p = (i - 1) >> 1
        if _before(f, k, heap[p, 0], heap[p, 1]):
            heap[i, 0] = heap[p, 0]
            heap[i, 1] = heap[p, 1]
            i = p
        else:
            break
    heap[i, 0] = f
    heap[i, 1] = k


@njit(cache=True, inline="always")
def _heap_push(heap: np.ndarray, size: int, f: int, k: int) -> int:
    """Push ``(f, k)`` onto the binary heap of ``size`` entries; return the new size."""
    _sift_up(heap, size, f, k)
    return size + 1


@njit(cache=True, inline="always")
def _heap_pop(heap: np.ndarray, size: int) -> int:
    """Remove the root of the heap of ``size`` entries (read it first); return the new size.

    Bottom-up: the hole goes down to a leaf along the smaller children, then the last entry is
    sifted up from there (about half the comparisons of a classic sift-down).
    """
    size -= 1
    if size == 0:
        return 0
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size:
            c += int(_before(heap[c + 1, 0], heap[c + 1, 1], heap[c, 0], heap[c, 1]))
        heap[i, 0] = heap[c, 0]
        heap[i, 1] = heap[c, 1]
        i = c
    _sift_up(heap, i, heap[size, 0], heap[size, 1])
    return size


@njit(cache=True, _nrt=False, error_model="numpy")
def _astar_slice(
    mask: np.ndarray, deltas: np.ndarray, rec: np.ndarray, recbits: np.ndarray, parent: np.ndarray,
    heap: np.ndarray, ints: np.ndarray, step: np.ndarray, goal: int, width: int, cell: float,
    diag_m1: float, vmask: int, budget: int,
) -> int:
    """At most ``budget`` expansions of A*; returns a status (RUNNING, FOUND, NO_PATH, GROW).

    ``rec[v] = (g, stamp)`` (``recbits`` its int64 view); ``ints = [heap size, expansions, open
    stamp]`` (the closed stamp is the open stamp + 1). ``heap[i] = (bits of f, key)`` with key
    ``(bits of g) & ~vmask | cell``. GROW asks the caller for a larger heap.

    The best successor of an expansion is held outside the heap (``hold``) and is popped without
    touching the heap when it comes before the heap's root, which on a grid is most expansions
    (the straight run towards the goal keeps ``f`` and grows ``g``). The queue is the heap plus
    the held entry, and a pop takes the smallest of both under the same total order, so the
    expansion order is exactly that of a plain binary heap.
    """
    size = ints[0]
    expansions = ints[1]
    open_s = float(ints[2])
    closed_s = open_s + 1.0
    cap = heap.shape[0]
    gr = goal // width
    gc = goal - gr * width
    status = NO_PATH
    held = False
    hf = hk = np.int64(0)
    while held or size > 0:
        if budget <= 0 or size + 9 > cap:
            status = RUNNING if budget <= 0 else GROW
            break
        if held and (size == 0 or _before(hf, hk, heap[0, 0], heap[0, 1])):
            q = hk & vmask
            held = False
        else:
            q = heap[0, 1] & vmask
            size = _heap_pop(heap, size)
        if rec[q, 1] == closed_s:
            continue  # a stale entry (see the module docstring)
        rec[q, 1] = closed_s
        g0 = rec[q, 0]
        expansions += 1
        budget -= 1
        if q == goal:
            status = FOUND
            break
        bits = mask[q]
        qr = q // width
        qc = q - qr * width
        for k in range(8):
            if not (bits >> k) & 1:
                continue
            j = q + deltas[k]
            ng = g0 + step[k]
            st = rec[j, 1]
            if st >= open_s and ng >= rec[j, 0]:
                continue  # for a closed cell always: the heuristic is consistent
            rec[j, 0] = ng
            if st < open_s:
                rec[j, 1] = open_s
            parent[j] = q
            fj = float_bits(ng + _octile(qr + DR[k], qc + DC[k], gr, gc, cell, diag_m1))
            kj = (recbits[j, 0] & ~vmask) | j
            if not held:
                hf, hk = fj, kj
                held = True
            elif _before(fj, kj, hf, hk):
                size = _heap_push(heap, size, hf, hk)
                hf, hk = fj, kj
            else:
                size = _heap_push(heap, size, fj, kj)
    if held:
        size = _heap_push(heap, size, hf, hk)
    ints[0] = size
    ints[1] = expansions
    return status


@njit(cache=True)
def _astar_begin(rec: np.ndarray, recbits: np.ndarray, heap: np.ndarray, ints: np.ndarray, start: int,
                 goal: int, width: int, cell: float, diag_m1: float, vmask: int) -> None:
    """Start a new call: a fresh pair of stamps, the start cell on the heap."""
    ints[2] += 2
    open_s = float(ints[2])
    rec[start, 0] = 0.0
    rec[start, 1] = open_s
    gr = goal // width
    sr = start // width
    heap[0, 0] = float_bits(_octile(sr, start - sr * width, gr, goal - gr * width, cell, diag_m1))
    heap[0, 1] = (recbits[start, 0] & ~vmask) | start
    ints[0] = 1
    ints[1] = 0


class AStarWorkspace:
    """Buffers of A* on one map, reused by every call (see the module docstring).

    Parameters
    ----------
    mask
        ``(H * W,)`` uint8 move mask (bit ``k``: move ``k`` of :data:`planner.grid.NEIGHBOUR_OFFSETS` allowed).
    width
        Grid width.
    """

    def __init__(self, mask: np.ndarray, width: int) -> None:
        self.mask = np.ascontiguousarray(mask, dtype=np.uint8)
        n = self.mask.shape[0]
        self.width = int(width)
        self.deltas = (NEIGHBOUR_OFFSETS[:, 0] * self.width + NEIGHBOUR_OFFSETS[:, 1]).astype(np.int64)
        self.rec = np.empty((n, 2))
        self.rec[:, 1] = -1.0  # no stamp of any call
        self.recbits = self.rec.view(np.int64)
        self.vmask = index_mask(n)
        self.parent = np.empty(n, np.int64)
        self.heap = np.empty((1024, 2), np.int64)
        self.ints = np.zeros(3, np.int64)
        self.busy = threading.Lock()

    def run(self, start: int, goal: int, step: np.ndarray, cell: float, diag_m1: float = SQRT2_M1,
            time_limit_s: float | None = None, should_stop: Callable[[], bool] | None = None,
            algorithm: str = "astar") -> tuple[np.ndarray, int, float]:
        """A* from ``start`` to ``goal`` (flat indices); returns ``(flat path, expansions, seconds)``.

        ``step`` holds the 8 move lengths, ``diag_m1`` the heuristic's diagonal/straight ratio
        minus one (0 for unit diagonals, pyastar2d's metric). Raises
        :class:`~planner.errors.SearchStopped` (see :func:`run_in_slices`).
        """
        if self.ints[2] > 2**52:  # stamps exhausted (never in practice): clear once
            self.rec[:, 1] = -1.0
            self.ints[2] = 0
        step = np.ascontiguousarray(step, dtype=np.float64)
        _astar_begin(self.rec, self.recbits, self.heap, self.ints, start, goal, self.width, cell, diag_m1,
                     self.vmask)
        status = [RUNNING]

        def one_slice(budget: int) -> tuple[bool, int]:
            end = int(self.ints[1]) + budget
            while True:
                status[0] = _astar_slice(self.mask, self.deltas, self.rec, self.recbits, self.parent, self.heap,
                                         self.ints, step, goal, self.width, cell, diag_m1, self.vmask,
                                         end - int(self.ints[1]))
                if status[0] != GROW:
                    return status[0] != RUNNING, int(self.ints[1])
                grown = np.empty((2 * self.heap.shape[0], 2), np.int64)
                grown[: self.heap.shape[0]] = self.heap
                self.heap = grown

        elapsed = run_in_slices(one_slice, algorithm, time_limit_s, should_stop, first_budget=1 << 16)
        expansions = int(self.ints[1])
        if status[0] != FOUND:
            return np.empty(0, np.int64), expansions, elapsed
        return trace_back(self.parent, start, goal), expansions, elapsed


_WORKSPACES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_WS_LOCK = threading.Lock()


def workspace(problem: SearchProblem) -> AStarWorkspace:
    """The cached workspace of a prepared problem (built on first use)."""
    with _WS_LOCK:
        ws = _WORKSPACES.get(problem)
        if ws is None:
            ws = AStarWorkspace(successor_mask(problem.tables.succ), problem.width)
            _WORKSPACES[problem] = ws
        return ws


@functools.cache
def _warm_up() -> None:
    """Compile (or load from the cache) the kernels, so that ``time_s`` excludes JIT compilation."""
    AStarWorkspace(np.zeros(1, np.uint8), 1).run(0, 0, np.ones(8), 1.0)


def search(problem: SearchProblem, time_limit_s: float | None = None,
           should_stop: Callable[[], bool] | None = None) -> SearchOutput:
    """Textbook A* on a prepared problem (see the module docstring).

    ``time_limit_s`` and ``should_stop`` are checked between slices of about 0.05 s; either one
    ends the search with :class:`~planner.errors.SearchStopped`. Ctrl-C is answered as promptly.
    """
    check_stop_options(time_limit_s, should_stop)
    cm = problem.scenario.costmap
    step = step_lengths_m(cm.cell_size_m)
    _warm_up()
    ws = workspace(problem)
    if not ws.busy.acquire(blocking=False):  # the same problem searched on another thread
        ws = AStarWorkspace(ws.mask, ws.width)
        ws.busy.acquire()
    try:
        path, expansions, elapsed = ws.run(problem.start_index, problem.goal_index, step, cm.cell_size_m,
                                           time_limit_s=time_limit_s, should_stop=should_stop)
    finally:
        ws.busy.release()
    paths = [problem.cells(path)] if len(path) else []
    return SearchOutput(paths, expansions, elapsed)
