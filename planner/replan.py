"""Replanning on the rover's belief map: the planner side of "the world is not the map".

The simulator drives through a ground truth that differs from the orbital map; its sensor keeps a
*belief* (per cell: blocked or not, and an elevation). When a cell of the remaining path becomes
blocked (:func:`remaining_blocked`) or the remaining path's predicted energy moves by more than
:data:`DEFAULT_COST_CHANGE` (25 %, :func:`cost_changed`), it stops and asks a :class:`Replanner`
for a new path from its current cell. This module never sees the simulator's belief object: the
caller passes numpy arrays.

Decisions (each one is a rule that stays the same through a drive):

* **Passability is the belief mask.** ``blocked`` already holds map rocks and slope-blocked cells
  as the caller sees them; every other cell is passable. The orbital slope limit is not applied
  again on top of it, so a cell the sensor has seen free is never re-blocked by the orbital slope
  (the belief costmap is built with ``max_slope_deg=None``). ``elevation_m=None`` keeps the orbital
  elevation. :meth:`Replanner.initial` plans on the orbital scenario itself (slope limit included),
  exactly as :func:`planner.plan.plan` does.
* **astar: incremental D* Lite.** One :class:`planner.dstar_lite.DStarLite` lives through the drive,
  primed on the orbital passability by :meth:`Replanner.initial`. Each replan moves its start to
  the current cell, passes the cells whose blocked state changed since the previous call (a diff
  against the previous mask) to ``update_cells`` and repairs with ``compute()``. Its path is a
  shortest path (same length as a fresh ``astar`` on the belief; the cells may differ on ties).
  :meth:`Replanner.initial` itself returns the ``astar`` plan of :func:`planner.plan.plan`.
* **astar-norm, astar-po: a fresh search from the current cell.** The paper's selection rules are
  re-run on the scenario rebuilt from the belief (its obstacles and elevation, start = current
  cell), so a replan equals ``plan(rebuilt, algorithm)``. The author's MATLAB ``DstarPO`` is not
  described in the paper; a fresh search is what the paper's rules define, while an incremental
  variant would need a rule for which open-list labels survive a cost change (their min-max
  normalisation ranges change with every label), which the paper does not give. Note that the
  normalised elevation criterion ``e`` is min-max normalised over the *belief's* elevation.
* **pareto: the front recomputed from the current cell, one path chosen by ``choice``.**
  ``"min-energy"`` (default): the front path with the least predicted ``energy_j``
  (:func:`planner.objectives.path_metrics` on the belief, turns included); ties go to the lowest
  index (the front is sorted by its first objective). ``"nearest"``: the path whose predicted total
  cost vector, ``spent + remaining``, is nearest to the original choice's vector, each objective
  scaled by the initial front's range (a zero range counts as 1). The original choice is the
  min-energy path of the initial front; ``spent`` is the objective vector of the cells driven so
  far, summed over the prefixes of the returned paths up to each replan's current cell (on the
  tables each was planned on). If the current cell is not on the last returned path, that path's
  prefix is unknown and ``spent`` is left as it was. A front too large for the memory bound gives
  ``found=False`` with the bound's message as ``reason`` instead of raising mid-drive.
* **Table cost.** Rebuilding the belief problem with :func:`planner.problem.prepare` takes about
  as long as a search on the 100 x 100 ``mars`` map (measured 12-21 ms per replan, against
  14-31 ms of search for astar-norm/astar-po and 4-7 ms for pareto; ``benchmarks/bench_replan.py``),
  so the cost tables are built once per distinct elevation on the all-passable graph and only the
  costmap and the successor table are rebuilt from the mask
  (:class:`planner.replan_rules.BeliefBuilder`; 2-3.5 ms per replan).
  ``time_s`` covers the search alone (for astar: D* Lite's updates and repair), ``build_time_s``
  the belief problem.

:func:`plan_with_obstacles` runs the same code once on a given map (the "omniscient" plan on the
ground truth's full hazard map).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from planner.dstar_lite import DStarLite
from planner.errors import InputError
from planner.grid import check_cell
from planner.objectives import MoveTables, PathMetrics, path_metrics, path_objectives
from planner.plan import check_algorithms
from planner.problem import SearchProblem, prepare
from planner.replan_rules import (
    CHOICES,
    DEFAULT_COST_CHANGE,
    UNREACHABLE,
    BeliefBuilder,
    ReplanResult,
    blocked_reason,
    check_elevation,
    check_mask,
    choose_min_energy,
    choose_nearest,
    cost_changed,
    not_found_result,
    path_energy_j,
    remaining_blocked,
    result_from_plan,
    search_or_reason,
)
from planner.scenarios import Scenario

__all__ = ["ALGORITHMS", "CHOICES", "DEFAULT_COST_CHANGE", "UNREACHABLE", "ReplanResult", "Replanner",
           "cost_changed", "path_energy_j", "plan_with_obstacles", "remaining_blocked"]

#: Algorithms a :class:`Replanner` drives.
ALGORITHMS = ("astar", "astar-norm", "astar-po", "pareto")

_DSTAR_WARM = False


def _warm_dstar() -> None:
    """Compile (or load) D* Lite's update kernel on a tiny grid, so that ``time_s`` excludes JIT."""
    global _DSTAR_WARM
    if not _DSTAR_WARM:
        d = DStarLite(np.ones((2, 2), dtype=bool), 1.0, goal=(1, 1), start=(0, 0))
        d.compute()
        d.update_cells(np.array([[0, 1]], dtype=np.int64), np.array([False]))
        d.compute()
        _DSTAR_WARM = True


def _check(algorithm: str, choice: str) -> None:
    check_algorithms([algorithm])
    if algorithm not in ALGORITHMS:
        raise InputError(f"replanning supports {', '.join(ALGORITHMS)}, not {algorithm!r}")
    if choice not in CHOICES:
        raise InputError(f"unknown pareto choice {choice!r} (choose from {', '.join(CHOICES)})")


class Replanner:
    """Plans once on the orbital map, then replans from the rover's cell on its belief.

    Parameters
    ----------
    source
        The orbital :class:`planner.scenarios.Scenario`, or a :class:`planner.problem.SearchProblem`
        prepared from it (its corner option is then used).
    algorithm
        ``astar``, ``astar-norm``, ``astar-po`` or ``pareto``.
    choice
        pareto's rule for the path to drive: ``"min-energy"`` (default) or ``"nearest"`` (see the
        module docstring); ignored by the other algorithms.
    corner_cutting
        Allow diagonal moves past a blocked side cell (ignored for a prepared problem).
    cache
        Reuse cost tables while the belief elevation is unchanged (see
        :class:`planner.replan_rules.BeliefBuilder`).
    **options
        Passed to the search (e.g. ``objectives``, ``epsilon`` for pareto).

    Attributes
    ----------
    replans
        Number of :meth:`replan` calls so far.
    dstar_initial_expansions
        astar: expansions of D* Lite's first, full search (made by :meth:`initial`).

    Examples
    --------
    >>> from planner.scenarios import mars
    >>> rp = Replanner(mars(), "astar")
    >>> first = rp.initial()
    >>> blocked = ~mars().costmap.passable
    >>> blocked[tuple(first.cells[5])] = True
    >>> rp.replan(tuple(first.cells[3]), blocked).found
    True
    """

    def __init__(self, source: Scenario | SearchProblem, algorithm: str, choice: str = "min-energy",
                 corner_cutting: bool = False, cache: bool = True, **options: Any) -> None:
        _check(algorithm, choice)
        if isinstance(source, SearchProblem):
            self._problem: SearchProblem | None = source
            self.scenario = source.scenario
            corner_cutting = source.corner_cutting
        else:
            self._problem = None
            self.scenario = source
        self.algorithm = algorithm
        self.choice = choice
        self.corner_cutting = bool(corner_cutting)
        self.options = dict(options)
        self.builder = BeliefBuilder(self.scenario, self.corner_cutting, cache)
        self.replans = 0
        self.dstar_initial_expansions = 0
        self._dstar: DStarLite | None = None
        self._prev_blocked = ~self.scenario.costmap.passable
        self._metrics_cm = (self.scenario.costmap.elevation_m, self.scenario.costmap)
        self._started = False
        # pareto "nearest" state: anchor vector, scales, driven cost so far, last path and its tables
        self._anchor: np.ndarray | None = None
        self._ranges: np.ndarray | None = None
        self._spent: np.ndarray | None = None
        self._last: tuple[np.ndarray, MoveTables, tuple[str, ...]] | None = None

    @property
    def goal(self) -> tuple[int, int]:
        """The goal cell."""
        return self.scenario.goal

    def initial(self) -> ReplanResult:
        """The plan on the orbital map from the scenario's start (resets the drive's state).

        Returns
        -------
        ReplanResult
            The path :func:`planner.plan.plan` gives (pareto: the path the ``choice`` rule picks
            on the front, with the front kept).
        """
        t0 = time.perf_counter()
        problem = self._problem or prepare(self.scenario, self.corner_cutting)
        build = time.perf_counter() - t0 if self._problem is None else 0.0
        self._problem = problem
        self._started = True
        self._prev_blocked = ~self.scenario.costmap.passable
        self._spent = self._anchor = self._ranges = self._last = None
        if self.algorithm == "astar":
            _warm_dstar()
            cm = self.scenario.costmap
            self._dstar = DStarLite(cm.passable, cm.cell_size_m, self.scenario.goal, self.scenario.start,
                                    self.corner_cutting)
            self.dstar_initial_expansions = self._dstar.compute().expansions
        pr, reason = search_or_reason(problem, self.algorithm, self.options)
        if pr is None:
            return not_found_result(self.algorithm, reason.replace("belief", "orbital"), build_time_s=build)
        chosen = choose_min_energy(pr.paths) if self.algorithm == "pareto" else 0
        res = result_from_plan(pr, chosen, build)
        if self.algorithm == "pareto":
            front = res.front_objectives
            self._anchor = front[chosen].copy()
            self._ranges = np.ptp(front, axis=0)
            self._spent = np.zeros(front.shape[1])
            self._last = (res.cells, problem.tables, res.objectives)
        return res

    def replan(self, current_cell: tuple[int, int], blocked: np.ndarray,
               elevation_m: np.ndarray | None = None) -> ReplanResult:
        """The new path from ``current_cell`` to the goal on the belief.

        Parameters
        ----------
        current_cell
            The rover's cell ``(row, col)``.
        blocked
            ``(H, W)`` boolean belief mask: True where the rover believes it cannot drive (map
            rocks, slope-blocked cells and sensed hazards). Everything else is passable.
        elevation_m
            ``(H, W)`` belief elevation in metres, or ``None`` for the orbital elevation.

        Returns
        -------
        ReplanResult
            ``found`` False with a ``reason`` when the current cell or the goal is blocked or the
            goal is unreachable on the belief. :meth:`initial` is called first if it was not.
        """
        if not self._started:
            self.initial()
        shape = self.scenario.costmap.shape
        cell = check_cell("current cell", current_cell, shape)
        mask = check_mask("blocked", blocked, shape)
        elev = check_elevation(elevation_m, self.scenario.costmap.elevation_m, shape)
        self.replans += 1
        if self.algorithm == "astar":
            return self._replan_dstar(cell, mask, elev)
        if self.algorithm == "pareto":
            self._advance_spent(cell)
        reason = blocked_reason(mask, cell, self.goal)
        if reason:
            return not_found_result(self.algorithm, reason)
        t0 = time.perf_counter()
        problem = self.builder.problem(mask, elev, cell)
        build = time.perf_counter() - t0
        pr, reason = search_or_reason(problem, self.algorithm, self.options)
        if pr is None:
            return not_found_result(self.algorithm, reason, build_time_s=build)
        if self.algorithm != "pareto":
            return result_from_plan(pr, 0, build)
        if self.choice == "nearest":
            front = np.array(pr.extra["front_objectives"], dtype=float)
            chosen = choose_nearest(self._spent + front, self._anchor, self._ranges)
        else:
            chosen = choose_min_energy(pr.paths)
        res = result_from_plan(pr, chosen, build)
        self._last = (res.cells, problem.tables, res.objectives)
        return res

    # -- internals ------------------------------------------------------------------------------

    def _replan_dstar(self, cell: tuple[int, int], mask: np.ndarray, elev: np.ndarray) -> ReplanResult:
        assert self._dstar is not None
        t0 = time.perf_counter()
        self._dstar.move_start(cell)
        changed = np.argwhere(mask != self._prev_blocked)
        self._dstar.update_cells(changed, ~mask[changed[:, 0], changed[:, 1]])
        out = self._dstar.compute()
        elapsed = time.perf_counter() - t0
        self._prev_blocked = mask
        if not out.found:
            reason = blocked_reason(mask, cell, self.goal) or UNREACHABLE
            return not_found_result("astar", reason, out.expansions, elapsed)
        return ReplanResult("astar", out.cells, True, "", out.expansions, elapsed, 0.0,
                            self._metrics(out.cells, elev))

    def _metrics(self, cells: np.ndarray, elev: np.ndarray) -> PathMetrics:
        """Metrics on the belief elevation (they do not depend on the blocked mask)."""
        if not np.array_equal(self._metrics_cm[0], elev):
            self._metrics_cm = (elev, self.builder.costmap(np.zeros(elev.shape, dtype=bool), elev))
        sc = self.scenario
        return path_metrics(cells, self._metrics_cm[1], sc.rover, sc.sun, sc.gravity_mps2)

    def _advance_spent(self, cell: tuple[int, int]) -> None:
        """Add the driven prefix of the last returned path (up to ``cell``) to ``spent``."""
        if self._last is None or self._spent is None:
            return
        cells, tables, names = self._last
        hit = np.flatnonzero((cells[:, 0] == cell[0]) & (cells[:, 1] == cell[1]))
        if not len(hit):
            return
        self._spent = self._spent + path_objectives(cells[: hit[0] + 1], tables, names, self.scenario.costmap.shape[1])
        self._last = None


def plan_with_obstacles(
    scenario: Scenario, algorithm: str, obstacle_mask: np.ndarray, elevation_m: np.ndarray | None = None,
    start: tuple[int, int] | None = None, corner_cutting: bool = False, keep_map_obstacles: bool = False,
    **options: Any,
) -> ReplanResult:
    """One plan of ``algorithm`` on a given map (e.g. the omniscient plan on the ground truth).

    Parameters
    ----------
    scenario
        The orbital scenario (rover, sun, gravity, goal; its elevation when ``elevation_m`` is None).
    algorithm
        ``astar``, ``astar-norm``, ``astar-po`` or ``pareto`` (always a fresh search; pareto picks
        its path by ``"min-energy"``, the only rule that needs no earlier choice).
    obstacle_mask
        ``(H, W)`` boolean mask of the cells that cannot be driven: it *is* the passability, as
        ``blocked`` is for :meth:`Replanner.replan` (no slope limit is added).
    elevation_m
        ``(H, W)`` elevation in metres, or ``None`` for the scenario's.
    start
        Start cell (default: the scenario's start).
    corner_cutting
        Allow diagonal moves past a blocked side cell.
    keep_map_obstacles
        Also block the scenario's own impassable cells (rocks and slope), OR-ed with the mask.
    **options
        Passed to the search; ``choice`` other than ``"min-energy"`` is refused.

    Returns
    -------
    ReplanResult
        As :meth:`Replanner.replan` returns.
    """
    choice = options.pop("choice", "min-energy")
    _check(algorithm, choice)
    if choice != "min-energy":
        raise InputError("plan_with_obstacles chooses pareto paths by 'min-energy' ('nearest' needs an earlier plan)")
    shape = scenario.costmap.shape
    cell = check_cell("start", start if start is not None else scenario.start, shape)
    mask = check_mask("obstacle_mask", obstacle_mask, shape)
    if keep_map_obstacles:
        mask = mask | ~scenario.costmap.passable
    elev = check_elevation(elevation_m, scenario.costmap.elevation_m, shape)
    reason = blocked_reason(mask, cell, scenario.goal)
    if reason:
        return not_found_result(algorithm, reason)
    t0 = time.perf_counter()
    problem = BeliefBuilder(scenario, corner_cutting).problem(mask, elev, cell)
    build = time.perf_counter() - t0
    pr, reason = search_or_reason(problem, algorithm, options)
    if pr is None:
        return not_found_result(algorithm, reason, build_time_s=build)
    return result_from_plan(pr, choose_min_energy(pr.paths) if algorithm == "pareto" else 0, build)
