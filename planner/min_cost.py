"""A single minimum-cost path (``astar --cost NAME``): A* on the cells or the heading lattice.

* ``cost="length"`` is textbook A* (:func:`planner.astar.search`, today's ``astar``).
* ``cost="energy"`` minimises the energy the rover spends, turns included: A* over the heading
  lattice of :mod:`planner.lattice` (states ``(cell, heading of arrival)``), so the path's
  ``energy_j`` metric is the smallest of any path (and equals the smallest ``energy_j`` of the
  exact ``(length, energy)`` Pareto front).
* ``cost="climb"`` and ``cost="solar"`` do not depend on the previous heading: A* on the cells.

Heuristics are closed-form lower bounds of the cost-to-goal that are consistent (each is a
function ``F(D, dz)`` of the octile distance ``D`` and height difference to the goal with
``F(D_s) <= c(s, t) + F(D_t)``):

* energy: ``max(0, m g (crr D + z_goal - z)) / eta`` (a sum of ``max(0, x_i)`` is at least
  ``max(0, sum x_i)``; turns only add);
* climb: ``max(0, z_goal - z)``;
* solar: ``min_rate x D`` with ``min_rate`` the smallest misalignment per metre of any move.

Ties on ``f`` go to the larger ``g``, then to the smaller state index; successors come in the
grid's neighbour order. The open list and the trace-back are the ones the other searches use
(:func:`planner.label_heap.heap_push`, :func:`planner.astar.trace_back`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np
from numba import njit

from planner.astar import search as astar_search
from planner.astar import trace_back
from planner.errors import InputError
from planner.grid import octile_distance
from planner.label_heap import heap_pop, heap_push
from planner.lattice import SearchGraph, search_graph
from planner.objectives import path_objectives
from planner.problem import SearchOutput, SearchProblem

#: Costs a single path can minimise (``--cost``).
COSTS: tuple[str, ...] = ("length", "energy", "climb", "solar")
#: Columns of an open-list row: f, -g (larger g first on equal f), state.
LABEL_ROW = 3


@njit(cache=True)
def min_cost_kernel(succ, cost, heur, start, goal):  # noqa: ANN001, ANN201
    """A* over a successor table ``succ`` (``(S, 8)``) with move costs ``cost`` (``(S, 8)``, non-negative)
    and a consistent heuristic ``heur`` (``(S,)``); returns (flat path of states, expansions, cost).

    The path is empty (cost ``inf``) when the goal cannot be reached.
    """
    n = succ.shape[0]
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    done = np.zeros(n, np.bool_)
    cap = 1024
    hp = np.empty((cap + 1, LABEL_ROW))
    g[start] = 0.0
    hp[0, 0] = heur[start]
    hp[0, 1] = -0.0
    hp[0, 2] = start
    size = 1
    expansions = 0
    found = False
    while size > 0:
        g0 = -hp[0, 1]
        s = int(hp[0, 2])
        size = heap_pop(hp, size, LABEL_ROW, LABEL_ROW)
        if done[s] or g0 > g[s]:
            continue
        done[s] = True
        expansions += 1
        if s == goal:
            found = True
            break
        for k in range(8):
            t = succ[s, k]
            if t < 0 or done[t]:
                continue
            ng = g0 + cost[s, k]
            if ng < g[t]:
                g[t] = ng
                parent[t] = s
                if size == cap:
                    cap *= 2
                    grown = np.empty((cap + 1, LABEL_ROW))
                    grown[:size] = hp[:size]
                    hp = grown
                hp[cap, 0] = ng + heur[t]
                hp[cap, 1] = -ng
                hp[cap, 2] = t
                size = heap_push(hp, size, LABEL_ROW, LABEL_ROW)
    if not found:
        return np.empty(0, np.int64), expansions, np.inf
    return trace_back(parent, start, goal), expansions, g[goal]


def cost_heuristic(problem: SearchProblem, cost: str) -> np.ndarray:
    """Consistent closed-form lower bound of the cost-to-goal of every cell (see the module docstring)."""
    sc = problem.scenario
    cm = sc.costmap
    h, w = cm.shape
    rows, cols = np.divmod(np.arange(h * w), w)
    gr, gc = sc.goal
    dist_m = np.asarray(octile_distance(rows - gr, cols - gc), dtype=float) * cm.cell_size_m
    dz_m = cm.elevation_m[gr, gc] - cm.elevation_m.ravel()
    if cost == "length":
        return dist_m
    if cost == "energy":
        rover = sc.rover
        work = rover.mass_kg * sc.gravity_mps2 * (rover.crr * dist_m + dz_m)
        return np.maximum(work, 0.0) / rover.drive_efficiency
    if cost == "climb":
        return np.maximum(dz_m, 0.0)
    table = problem.tables.objective(cost)
    ok = problem.tables.succ >= 0
    rate = float((table[ok] / problem.tables.length[ok]).min()) if ok.any() else 0.0
    return max(rate, 0.0) * dist_m


def _warm(graph: SearchGraph) -> None:
    """Compile (or load from the cache) the kernel for these argument types, outside the timing."""
    min_cost_kernel(graph.succ, graph.costs[0], np.zeros(graph.succ.shape[0]), graph.start, graph.start)


def search(problem: SearchProblem, cost: str = "length", time_limit_s: float | None = None,
           should_stop: Callable[[], bool] | None = None) -> SearchOutput:
    """The path of smallest ``cost`` (one of :data:`COSTS`) from start to goal.

    Parameters
    ----------
    problem
        The prepared scenario.
    cost
        ``length`` (textbook A*, :func:`planner.astar.search`), ``energy`` (turns included, on the
        heading lattice), ``climb`` or ``solar`` (on the cells).
    time_limit_s, should_stop
        Stop the ``length`` search (:func:`planner.astar.search`) between slices; the other costs'
        searches are short (one label per state) and take neither.

    Returns
    -------
    SearchOutput
        One path (none when the goal is unreachable); ``extra`` holds ``cost``, ``cost_value``
        (the path's summed cost), ``heading_lattice`` and ``states``.
    """
    if cost not in COSTS:
        raise InputError(f"unknown cost {cost!r} (choose from {', '.join(COSTS)})")
    if cost != "length" and (time_limit_s is not None or should_stop is not None):
        raise InputError(f"--time-limit applies to astar with --cost length, not {cost!r}")
    if cost == "length":
        out = astar_search(problem, time_limit_s=time_limit_s, should_stop=should_stop)
        value = (float(path_objectives(out.paths[0], problem.tables, ("length",), problem.width)[0])
                 if out.paths else float("inf"))
        extra = {"cost": cost, "cost_value": value, "heading_lattice": False,
                 "states": int(problem.tables.succ.shape[0])}
        return dataclasses.replace(out, extra={**out.extra, **extra})
    tables = problem.tables
    tables.objective(cost)  # InputError for solar without a sun
    graph = search_graph(tables, (cost,), problem.start_index, problem.goal_index)
    c = graph.costs[0]
    if (c[graph.succ >= 0] < 0).any():
        raise InputError(f"--cost {cost} needs non-negative move costs (switch regeneration off for energy)")
    heur = np.ascontiguousarray(graph.lift(cost_heuristic(problem, cost)))
    _warm(graph)
    t0 = time.perf_counter()
    states, expansions, value = min_cost_kernel(graph.succ, c, heur, graph.start, graph.goal)
    elapsed = time.perf_counter() - t0
    paths = [problem.cells(graph.cells_of(states))] if len(states) else []
    extra = {"cost": cost, "cost_value": float(value), "heading_lattice": graph.lattice is not None,
             "states": int(graph.succ.shape[0])}
    return SearchOutput(paths, int(expansions), elapsed, extra)
