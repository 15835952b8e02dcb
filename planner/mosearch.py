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
  per objective (compiled, :mod:`planner.backward_kernel`); on the lattice, objectives without a turn term take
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
* **Open lists**: array-based heaps of float rows ordered lexicographically, so ties go by
  creation order: BOA* a binary heap over ``(f1, f2, id)`` that keeps the next label out of the
  heap when an expansion generated it (:mod:`planner.boa_kernel`); LTMOA* the 4-ary heap of
  :mod:`planner.label_heap` over ``(f, id)``. Labels grow by doubling.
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
  By default the bound lets the search state take :data:`MEMORY_FRACTION` (a half) of the
  available memory (``--memory-fraction``), at :func:`label_bytes` per generated label: for BOA*
  the labels' 8 bytes (cell, parent) plus the open list's 40-byte rows, which grow with the open
  labels only, measured on the 1000x1000 map (:data:`BOA_LABEL_BYTES`); 80 + 16 d for LTMOA*.
* **Set-up**: the search graph, tolerances and heuristics are cached per problem and setting
  (problems are immutable), and the heuristics are compiled Dijkstras (:mod:`planner.backward_kernel`),
  so small searches are not dominated by set-up.

Paths come one per distinct Pareto-optimal cost vector, sorted by the first objective (then the
others). ``time_s`` covers building the search graph (the heading lattice's tables), the
heuristics and the search (only the search when they come from the per-problem cache,
``extra["cached"]``), not the JIT compilation (kernels are
compiled with ``cache=True`` and warmed on a tiny grid before the clock starts).
"""

from __future__ import annotations

import time
import weakref
from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import njit

from planner.backward_kernel import backward_dijkstra, reverse_moves
from planner.boa_kernel import boa_kernel
from planner.errors import FrontTooLarge, InputError
from planner.label_heap import STATUS_OK, STATUS_TOO_MANY
from planner.lattice import SearchGraph, search_graph
from planner.ltmoa_kernel import ltmoa_kernel
from planner.objectives import OBJECTIVE_NAMES, MoveTables, path_objectives
from planner.pareto import hypervolume, nondominated_mask, reference_point
from planner.problem import SearchOutput, SearchProblem
from planner.readonly import readonly

#: Share of the available memory (``MemAvailable``) the search state may take by default
#: (``--memory-fraction``); see :func:`label_bytes`.
MEMORY_FRACTION = 0.5
#: Upper bound of the label bound, whatever the memory: label ids are ``int32``.
MAX_LABELS_CAP = 2**31 - 1
#: Peak bytes per generated BOA* label (see :func:`label_bytes`): 16 for cell and parent while
#: their arrays double (old and new copies), plus 2 for the open rows (40 bytes, at most ~5 % of
#: the labels open at once: 3 % measured on the 300x300 map, 1.5 % on 1000x1000).
BOA_LABEL_BYTES = 18
#: Relative tolerance of cost comparisons (see the module docstring).
REL_TOL = 1e-9
#: Default heuristic on the heading lattice (see :func:`search`).
HEURISTIC = "lattice"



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

    One compiled backward Dijkstra per objective over the reversed graph of ``succ`` (built once,
    :func:`planner.backward_kernel.reverse_moves`; zero-cost moves are edges).

    Returns
    -------
    numpy.ndarray
        ``(len(costs), n)`` float array.
    """
    succ = readonly(succ, np.int32)  # one compiled kernel, whoever built the table (planner.readonly)
    ptr, src, move, stride = reverse_moves(succ)
    out = np.empty((len(costs), succ.shape[0]))
    for j, c in enumerate(costs):
        out[j] = backward_dijkstra(ptr, src, move, readonly(c, np.float64), int(goal), stride)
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


@njit(cache=True)
def _cost_range(succ, c):  # noqa: ANN001, ANN202
    """Smallest cost and largest absolute cost over the moves of ``succ`` (``inf``, 0 without moves)."""
    lo = np.inf
    hi = 0.0
    for s in range(succ.shape[0]):
        for k in range(succ.shape[1]):
            if succ[s, k] >= 0:
                v = c[s, k]
                lo = min(lo, v)
                hi = max(hi, abs(v))
    return lo, hi


def tolerances(costs: Sequence[np.ndarray], succ: np.ndarray, shape: tuple[int, int],
               check: bool = False) -> np.ndarray:
    """Absolute comparison tolerance of each objective: 1e-9 x max(1, max move cost x (rows + cols)).

    With ``check``, raise ``InputError`` when a move has a negative cost (the searches need none).
    """
    succ = readonly(succ, np.int32)
    out = []
    for c in costs:
        lo, biggest = _cost_range(succ, readonly(c, np.float64))
        if check and lo < 0:
            raise InputError("pareto needs non-negative move costs (switch regeneration off for energy)")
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
    """Bytes of search state per generated label (what :func:`default_max_labels` divides by).

    BOA*: :data:`BOA_LABEL_BYTES`. A label is 8 bytes (cell and parent, ``int32``), 16 at the
    moment its arrays double (the old array and the copy; the untouched rest of the new one costs
    no memory), and the open list's 40-byte rows grow with the open labels only, a few percent of
    all. Measured on the 1000x1000 map (38.8 M labels, 0.57 M open at the peak): 578 MB for the
    kernel arrays, 14.9 bytes per label; the bound takes the worst case, 18.
    LTMOA*: cell, parent, a ``d + 1`` float open-list row and a front entry per label, with room
    for the staircases' slack.
    """
    return BOA_LABEL_BYTES if boa else 8 + 8 * d + 8 * (d + 1) + 64


def default_max_labels(d: int, boa: bool, memory_fraction: float | None = None) -> int:
    """Label bound that keeps the search state within ``memory_fraction`` (default
    :data:`MEMORY_FRACTION`) of the available memory."""
    from planner.costmap import available_memory_bytes

    share = MEMORY_FRACTION if memory_fraction is None else float(memory_fraction)
    return max(1, int(min(MAX_LABELS_CAP, share * available_memory_bytes() // label_bytes(d, boa))))


_WARM = False


def _warm() -> None:
    """Compile (or load from the cache) every kernel on a 2x2 grid, outside any timing."""
    global _WARM
    if _WARM:
        return
    from planner.grid import neighbour_table

    succ = readonly(neighbour_table(np.ones((2, 2), dtype=bool)), np.int32)
    c = readonly(np.ones((4, 8)))  # as the planner's tables: read-only
    h = backward_heuristics(succ, [c], 3)[0] + tolerances([c], succ, (2, 2))[0]
    status, sols, st, par, *_ = boa_kernel(succ, c, c, h, h, 0, 3, 1e-9, 0.0, 100)
    _unwind(sols, st, par)
    ltmoa_kernel(succ, np.ones((3, 4, 8)), np.zeros((3, 4)), 0, 3, np.full(3, 1e-9), 0.0, 100)
    _WARM = True


#: Per-problem cache of search graphs, tolerances and heuristics (problems are immutable: their
#: tables are read-only, and a changed map is a new problem). Keyed weakly by the problem.
_CACHE: weakref.WeakKeyDictionary[SearchProblem, dict[tuple, tuple]] = weakref.WeakKeyDictionary()


def clear_cache(problem: SearchProblem | None = None) -> None:
    """Forget the cached graphs and heuristics of ``problem`` (of every problem with ``None``)."""
    if problem is None:
        _CACHE.clear()
    else:
        _CACHE.pop(problem, None)


def _prepared(problem: SearchProblem, names: tuple[str, ...], heading: bool | None,
              heuristic: str) -> tuple[SearchGraph, np.ndarray, np.ndarray, float, float, bool]:
    """(graph, tolerances, heuristics, graph time, heuristic time, cached) for one search setting."""
    key = (names, heading, heuristic, problem.start_index, problem.goal_index)
    per = _CACHE.setdefault(problem, {})
    if key in per:
        graph, tol, heur = per[key]
        return graph, tol, heur, 0.0, 0.0, True
    tables = problem.tables
    t0 = time.perf_counter()
    graph = search_graph(tables, names, problem.start_index, problem.goal_index, heading)
    t_graph = time.perf_counter() - t0
    tol = tolerances(graph.costs, graph.succ, problem.scenario.costmap.shape, check=True)
    t1 = time.perf_counter()
    heur = search_heuristics(graph, tables, names, heuristic == "lattice")
    t_heur = time.perf_counter() - t1
    per[key] = (graph, tol, heur)
    return graph, tol, heur, t_graph, t_heur, False


def run_kernel(succ: np.ndarray, costs: Sequence[np.ndarray], heur: np.ndarray, start: int, goal: int,
               tol: np.ndarray, eps: float, max_labels: int, boa: bool) -> tuple:
    """One BOA* or LTMOA* run: (status, solution labels, label cells, parents, expanded, generated,
    peak open rows)."""
    if not np.isfinite(heur[0, start]):
        return STATUS_OK, np.zeros(0, np.int32), None, None, 0, 0, 0
    succ = readonly(succ, np.int32)
    if boa:
        c1, c2 = (readonly(c, np.float64) for c in costs)
        return boa_kernel(succ, c1, c2, heur[0], heur[1], start, goal, tol[1], eps, int(max_labels))[:7]
    out = ltmoa_kernel(succ, np.stack(costs), np.ascontiguousarray(heur), start, goal, tol, eps, int(max_labels))
    return (*out, -1)


def search(
    problem: SearchProblem,
    objectives: Sequence[str] | str = ("length", "energy"),
    epsilon: float | None = None,
    max_labels: int | None = None,
    method: str = "auto",
    heading: bool | None = None,
    heuristic: str = HEURISTIC,
    memory_fraction: float | None = None,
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
        Memory bound in labels (default :func:`default_max_labels`); exceeding it raises
        :class:`planner.errors.FrontTooLarge`.
    memory_fraction
        Without ``max_labels``: the share of the available memory the search state may take
        (default :data:`MEMORY_FRACTION`).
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
    if memory_fraction is not None and not (0 < float(memory_fraction) <= 1):
        raise InputError(f"memory_fraction must be in (0, 1], got {memory_fraction!r}")
    if max_labels is None:
        max_labels = default_max_labels(len(names), use_boa, memory_fraction)
    if not (1 <= int(max_labels) <= MAX_LABELS_CAP):
        raise InputError(f"max_labels must be from 1 to {MAX_LABELS_CAP:,}, got {max_labels}")
    _warm()

    t0 = time.perf_counter()
    graph, tol, heur, t_graph, t_heur, cached = _prepared(problem, names, heading, heuristic)
    succ = graph.succ
    status, sols, st, par, expanded, generated, peak = run_kernel(
        succ, graph.costs, heur, graph.start, graph.goal, tol, eps, int(max_labels), use_boa)
    if status == STATUS_TOO_MANY:
        raise FrontTooLarge(
            f"the Pareto search passed its bound of {int(max_labels):,} labels ({len(sols)} front paths so far); "
            "raise it with --max-labels or --memory-fraction, try --epsilon 0.01 for an approximate front, "
            "or fewer objectives"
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
        "cached": cached,
        "max_labels": int(max_labels),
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
