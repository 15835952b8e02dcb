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

**Two kernels, the same choices.** Both make exactly the choices of recomputing the front and the
normalisation from scratch (:func:`reference_kernel` with ``incremental=False``, the original
kernel; tests compare them on random open lists and whole searches, and fixtures recorded from the
original kernel pin expansions and paths). The planner runs the **flat kernel**
(:mod:`planner.po_flat`: the open list or its front as dense criterion columns scanned with vector
instructions, ``O(m)`` per expansion at about half a nanosecond per member; ``astar-po`` starts on
the box kernel of :mod:`planner.po_box`, which keeps the open list and only the front's maxima,
and hands over to the front when the open list grows long), which was the faster
at every size measured (``benchmarks/bench_astar_po.py``, ``benchmarks/bench_scale.py``); the
**tree kernel** (:class:`PaperSearch`, ``kernel="tree"``) indexes the open list spatially and
selects by branch and bound:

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

from planner.astar import FOUND, NO_PATH, RUNNING, check_stop_options, run_in_slices
from planner.errors import InputError
from planner.grid import step_lengths_m
from planner.po_flat import FlatSearch, flat_kernel
from planner.po_front import _enter, _leave
from planner.po_reference import (
    AT_GOAL,
    MODE_MATLAB,
    MODE_NORM,
    MODE_PO,
    SKIP,
    SlicedSearch,
    kernel_arrays,
    pareto_front,
    reference_kernel,
    select,
    successor,
)
from planner.po_tree import _select_indexed, build_tree
from planner.problem import SearchOutput, SearchProblem


@njit(cache=True, _nrt=False)  # allocates nothing; no reference counting (see planner.po_flat)
def _paper_slice(
    succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray, s_in: np.ndarray,
    use_solar: bool, goal: int, mode: int, width: int, rect: np.ndarray, links: np.ndarray,
    leaf_of: np.ndarray, g: np.ndarray, parent: np.ndarray, state: np.ndarray, infront: np.ndarray,
    order_of: np.ndarray, cn: np.ndarray, wl: np.ndarray, omin: np.ndarray, omax: np.ndarray,
    fmin: np.ndarray, fmax: np.ndarray, stack_n: np.ndarray, stack_b: np.ndarray, out: np.ndarray,
    seeds: np.ndarray, ints: np.ndarray, budget: int,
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
            j, ng, sj = successor(q, d, succ, goal, g[q], step, state, g, parent)
            if sj == SKIP:
                continue
            if sj == AT_GOAL:
                found = True
                break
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


class PaperSearch(SlicedSearch):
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
        self.static = (*kernel_arrays(succ, step, h, e, s_in), bool(use_solar), int(goal), int(mode), self.width)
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
        self.stack_b = np.empty(256)  # [0, 128) DFS stack, [128, 144) scratch, [224, 256) bound coefficients
        self.seeds = np.empty(8, np.int64)  # the cells the last expansion opened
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

    def _slice(self, budget: int) -> int:
        return _paper_slice(
            *self.static, *self.tree, self.g, self.parent, self.state, self.infront, self.order_of,
            self.cn, self.wl, self.omin, self.omax, self.fmin, self.fmax, self.stack_n, self.stack_b,
            self.out, self.seeds, self.ints, budget)


def paper_kernel(
    succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray, s_in: np.ndarray,
    use_solar: bool, start: int, goal: int, mode: int, width: int | None = None,
) -> tuple[np.ndarray, int]:
    """Alg. 1 with the chosen selection rule on the indexed kernel, run to the end; returns
    ``(flat path, expansions)``, the same as :func:`reference_kernel` (``width`` defaults to a
    square grid)."""
    if width is None:
        width = int(round(math.sqrt(succ.shape[0])))
    return PaperSearch(succ, step, h, e, s_in, use_solar, start, goal, mode, width).run_to_end()


@functools.cache
def _warm_up(kernel: str) -> None:
    """Compile (or load from the cache) ``kernel`` (one of :data:`KERNELS`) for the planner's
    argument types, and only that one: a search never compiles the kernel it does not run. The
    flat kernel's ``astar-po`` hands over from the box kernel to the front kernel after its first
    expansion here (two cells open), so the hand-over and the front kernel are loaded too: a long
    search would otherwise compile them when its open list grows, inside a time limit and in
    the search's own process (:mod:`sim.experiments.workers` warms up before it forks)."""
    succ = np.full((4, 8), -1, np.int32)
    succ[0, 4], succ[0, 5], succ[1, 6] = 1, 2, 3
    for solar in (False, True):
        for mode in (MODE_NORM, MODE_PO):
            if kernel == "tree":
                paper_kernel(succ, np.ones(8), np.zeros(4), np.zeros(4), np.zeros((4, 8)), solar, 0, 3, mode, 2)
            else:
                flat_kernel(succ, np.ones(8), np.zeros(4), np.zeros(4), np.zeros((4, 8)), solar, 0, 3, mode,
                            box_until=1)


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


def kernel_inputs(problem: SearchProblem) -> tuple:
    """The kernels' inputs for ``problem``, the rule's mode aside: ``(succ, step, h, e, s_in,
    use_solar, start, goal)`` (:class:`planner.po_flat.FlatSearch`, :func:`reference_kernel`, ...)."""
    h, e, s_in, use_solar = criteria_layers(problem)
    arrays = kernel_arrays(problem.tables.succ, step_lengths_m(problem.scenario.costmap.cell_size_m), h, e, s_in)
    return (*arrays, use_solar, problem.start_index, problem.goal_index)


#: Kernels of the paper's searches: ``flat`` (:mod:`planner.po_flat`, vector scans of the open list
#: or its front; the default, fastest at every size measured) and ``tree`` (:class:`PaperSearch`,
#: the spatial index with branch and bound). Both make the same choices.
KERNELS = ("flat", "tree")


def _run(problem: SearchProblem, mode: int, name: str, time_limit_s: float | None,
         should_stop: Callable[[], bool] | None, kernel: str) -> SearchOutput:
    check_stop_options(time_limit_s, should_stop)
    if kernel not in KERNELS:
        raise InputError(f"unknown kernel {kernel!r} (choose from {', '.join(KERNELS)})")
    _warm_up(kernel)
    args = (*kernel_inputs(problem), mode)
    use_solar = args[5]
    t0 = time.perf_counter()
    run = FlatSearch(*args) if kernel == "flat" else PaperSearch(*args, problem.width)
    run_in_slices(run.advance, name, time_limit_s, should_stop)
    path = run.path()
    elapsed = time.perf_counter() - t0
    paths = [problem.cells(path)] if len(path) else []
    crit = ["g", "h", "e"] + (["s"] if use_solar else [])
    return SearchOutput(paths, run.expansions, elapsed, {"criteria": crit})


def search_norm(problem: SearchProblem, time_limit_s: float | None = None,
                should_stop: Callable[[], bool] | None = None, kernel: str = "flat") -> SearchOutput:
    """``astar-norm``: the paper's baseline (normalise over the whole open list).

    ``time_limit_s`` / ``should_stop``: see :func:`planner.astar.search`; ``kernel``: one of
    :data:`KERNELS` (the same choices either way).
    """
    return _run(problem, MODE_NORM, "astar-norm", time_limit_s, should_stop, kernel)


def search_po(problem: SearchProblem, time_limit_s: float | None = None,
              should_stop: Callable[[], bool] | None = None, kernel: str = "flat") -> SearchOutput:
    """``astar-po``: the paper's A*-PO (normalise over the open list's Pareto front)."""
    return _run(problem, MODE_PO, "astar-po", time_limit_s, should_stop, kernel)


def search_po_matlab(problem: SearchProblem, time_limit_s: float | None = None,
                     should_stop: Callable[[], bool] | None = None, kernel: str = "flat") -> SearchOutput:
    """``astar-po-matlab``: ablation reproducing the author's MATLAB code (smallest g on the front)."""
    return _run(problem, MODE_MATLAB, "astar-po-matlab", time_limit_s, should_stop, kernel)


__all__ = ["KERNELS", "MODE_MATLAB", "MODE_NORM", "MODE_PO", "FlatSearch", "PaperSearch", "criteria_layers",
           "flat_kernel", "kernel_inputs", "paper_kernel", "pareto_front",
           "reference_kernel", "search_norm", "search_po", "search_po_matlab", "select"]
