"""Heading-aware search: the lattice, the (length, energy) front with turns against brute force,
``astar --cost`` against plain Dijkstra, corridors and corners, and a huge epsilon."""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np
import pytest
import scipy.sparse as sp
from helpers import random_scenario
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from planner.errors import InputError
from planner.grid import HEADINGS_RAD, NEIGHBOUR_OFFSETS
from planner.lattice import NO_HEADING, heading_lattice, search_graph
from planner.mosearch import search, tolerances
from planner.objectives import move_energy_j, path_metrics, turn_energy_j
from planner.pareto import dominates, nondominated_mask
from planner.plan import SINGLE_PATH_ALGORITHMS, SearchProblem, plan, prepare
from planner.rover import EARTH_GRAVITY_MPS2, RoverParams
from planner.scenarios import from_arrays, load_scenario

FAST = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
ROVER = RoverParams(turn_energy_j_per_rad=60.0)


def _tol(problem: SearchProblem) -> np.ndarray:
    graph = search_graph(problem.tables, ("length", "energy"), problem.start_index, problem.goal_index)
    return tolerances(list(graph.costs), graph.succ, problem.scenario.costmap.shape)


def _simple_paths(problem: SearchProblem) -> list[list[int]]:
    """Every simple start-goal path of the grid graph (flat cells), by depth-first search."""
    succ = problem.tables.succ.tolist()
    start, goal = problem.start_index, problem.goal_index
    out: list[list[int]] = []
    path = [start]
    on = {start}

    def walk(s: int) -> None:
        if s == goal:
            out.append(list(path))
            return
        for t in succ[s]:
            if t >= 0 and t not in on:
                path.append(t)
                on.add(t)
                walk(t)
                on.discard(t)
                path.pop()

    walk(start)
    return out


def _scenario(rows: int, cols: int, seed: int, rocks: int) -> object:
    rng = np.random.default_rng(seed)
    occ = np.zeros((rows, cols), dtype=bool)
    free = [c for c in itertools.product(range(rows), range(cols)) if c not in ((0, 0), (rows - 1, cols - 1))]
    for i in rng.choice(len(free), size=rocks, replace=False):
        occ[free[i]] = True
    elev = rng.random((rows, cols)) * 1.5
    return from_arrays("tiny", occ, elev, 1.0, slope_limit=False, rover=ROVER)


# Grids with a real trade-off (two front paths) and 37 to 2922 simple paths; ``cell_level_wrong``
# marks those where the cell-level search (turns left out) gets the (length, energy_j) front wrong.
@pytest.mark.parametrize(("rows", "cols", "seed", "rocks", "cell_level_wrong"),
                         [(3, 4, 22, 0, True), (3, 4, 20, 1, True), (4, 4, 9, 1, True), (4, 4, 20, 2, True),
                          (4, 3, 15, 1, True), (4, 4, 16, 2, False), (3, 4, 1, 1, False)])
def test_front_with_turns_equals_brute_force(rows: int, cols: int, seed: int, rocks: int,
                                             cell_level_wrong: bool) -> None:
    sc = _scenario(rows, cols, seed, rocks)
    problem = prepare(sc)
    paths = _simple_paths(problem)
    assert paths, "the test map must connect its corners"
    # the enumerated paths' metrics come from path_metrics (turns included), not from the search tables
    metrics = [path_metrics(problem.cells(np.array(p)), sc.costmap, sc.rover, sc.sun, sc.gravity_mps2) for p in paths]
    points = np.array([[m.length_m, m.energy_j] for m in metrics])
    tol = _tol(problem)
    expected = points[nondominated_mask(points, tol)]
    expected = np.unique(np.round(expected, 9), axis=0)
    out = plan(problem, "pareto", objectives=("length", "energy"))
    assert out.extra["heading_lattice"] is True
    front = np.array(out.extra["front_objectives"])
    assert front.shape == expected.shape, (front, expected)
    np.testing.assert_allclose(front, expected, rtol=0, atol=1e-6)
    for m, vec in zip(out.paths, front, strict=True):  # the objective is the metric
        assert m.energy_j == pytest.approx(vec[1], rel=1e-12, abs=1e-9)
        assert m.length_m == pytest.approx(vec[0], rel=1e-12, abs=1e-9)
    assert len(front) == 2
    ltmoa = search(problem, ("length", "energy"), method="ltmoa")
    np.testing.assert_allclose(np.array(ltmoa.extra["front_objectives"]), front, rtol=0, atol=1e-6)
    cell = plan(problem, "pareto", objectives=("length", "energy"), heading=False)
    got = np.array([[m.length_m, m.energy_j] for m in cell.paths])
    same = got.shape == expected.shape and np.allclose(got, expected, rtol=0, atol=1e-6)
    assert same is not cell_level_wrong


def test_lattice_states_and_moves() -> None:
    sc = random_scenario(6, 7, 4, obstacle_fraction=0.2)
    problem = prepare(sc)
    lat = heading_lattice(problem.tables.succ, problem.start_index, problem.goal_index)
    succ = problem.tables.succ
    assert lat.cell[lat.start] == problem.start_index and lat.heading[lat.start] == NO_HEADING
    assert lat.cell[lat.goal] == problem.goal_index and lat.heading[lat.goal] == NO_HEADING
    assert (lat.cell[lat.heading == NO_HEADING] == sorted({problem.start_index, problem.goal_index})).all()
    assert (np.diff(lat.cell) >= 0).all()  # cell-major numbering
    for s in range(lat.size):
        for k in range(8):
            t = lat.succ[s, k]
            assert (t >= 0) == (succ[lat.cell[s], k] >= 0)
            if t >= 0:
                assert lat.cell[t] == succ[lat.cell[s], k]
                assert lat.heading[t] == (NO_HEADING if t == lat.goal else k)
    # every (cell, heading) state has an arrival move; at most 8 per cell plus start and goal
    assert lat.size <= 8 * succ.shape[0] + 2
    same = heading_lattice(succ, problem.start_index, problem.start_index)
    assert same.start == same.goal


def _plain_heading_dijkstra(problem: SearchProblem) -> float:
    """Smallest energy with turns, by Dijkstra over (cell, arrival heading) written with heapq."""
    sc = problem.scenario
    z = sc.costmap.elevation_m.ravel()
    succ = problem.tables.succ
    step = np.hypot(NEIGHBOUR_OFFSETS[:, 0], NEIGHBOUR_OFFSETS[:, 1]) * sc.costmap.cell_size_m
    start, goal = problem.start_index, problem.goal_index
    best: dict[tuple[int, int], float] = {(start, -1): 0.0}
    heap = [(0.0, start, -1)]
    while heap:
        g, s, h = heapq.heappop(heap)
        if g > best[(s, h)]:
            continue
        if s == goal:
            return g
        for k in range(8):
            t = int(succ[s, k])
            if t < 0:
                continue
            c = float(move_energy_j(step[k], z[t] - z[s], sc.rover, sc.gravity_mps2))
            if h >= 0:
                c += float(turn_energy_j(HEADINGS_RAD[k] - HEADINGS_RAD[h], sc.rover))
            if g + c < best.get((t, k), math.inf):
                best[(t, k)] = g + c
                heapq.heappush(heap, (g + c, t, k))
    return math.inf


def _cell_dijkstra(problem: SearchProblem, name: str) -> float:
    succ = problem.tables.succ
    n = succ.shape[0]
    src, k = np.nonzero(succ >= 0)
    graph = sp.csr_matrix((problem.tables.objective(name)[src, k], (src, succ[src, k])), shape=(n, n))
    return float(dijkstra(graph, indices=problem.start_index)[problem.goal_index])


@FAST
@given(rows=st.integers(2, 12), cols=st.integers(2, 12), seed=st.integers(0, 10**6),
       frac=st.sampled_from([0.0, 0.15, 0.3]))
def test_astar_cost_energy_equals_plain_heading_dijkstra(rows: int, cols: int, seed: int, frac: float) -> None:
    problem = prepare(random_scenario(rows, cols, seed, obstacle_fraction=frac, relief_m=3.0))
    expected = _plain_heading_dijkstra(problem)
    res = plan(problem, "astar", cost="energy")
    assert res.found == np.isfinite(expected)
    if res.found:
        assert res.extra["heading_lattice"] is True
        assert res.paths[0].energy_j == pytest.approx(expected, rel=1e-9, abs=1e-9)
        assert res.extra["cost_value"] == pytest.approx(expected, rel=1e-9, abs=1e-9)
    for name in ("climb", "solar", "length"):
        want = _cell_dijkstra(problem, name)
        got = plan(problem, "astar", cost=name)
        assert got.found == np.isfinite(want)
        if got.found:
            assert got.extra["cost_value"] == pytest.approx(want, rel=1e-9, abs=1e-9)


def test_astar_default_cost_is_length_and_bad_cost() -> None:
    problem = prepare(random_scenario(9, 9, 1, obstacle_fraction=0.2))
    assert plan(problem, "astar").paths == plan(problem, "astar", cost="length").paths
    with pytest.raises(InputError, match="unknown cost 'time'"):
        plan(problem, "astar", cost="time")
    nosun = prepare(random_scenario(5, 5, 1, sun=None))
    with pytest.raises(InputError, match="needs a sun"):
        plan(nosun, "astar", cost="solar")


def _corridor(cells: list[tuple[int, int]], shape: tuple[int, int]) -> object:
    occ = np.ones(shape, dtype=bool)
    for c in cells:
        occ[c] = False
    return from_arrays("corridor", occ, np.zeros(shape), 1.0, start=cells[0], goal=cells[-1],
                       slope_limit=False, rover=ROVER)


def test_straight_corridor_and_one_corner() -> None:
    straight = [(1, c) for c in range(1, 9)]
    corner = [(1, c) for c in range(1, 6)] + [(r, 5) for r in range(2, 6)]
    flat_j_per_m = float(move_energy_j(1.0, 0.0, ROVER, EARTH_GRAVITY_MPS2))
    for cells, turns in ((straight, 0.0), (corner, ROVER.turn_energy_j_per_rad * math.pi / 2)):
        sc = _corridor(cells, (7, 10))
        moves = len(cells) - 1
        for res in (plan(sc, "astar", cost="energy"), plan(sc, "pareto", objectives="length,energy")):
            assert len(res.paths) == 1 and res.paths[0].cells == tuple(cells)
            assert res.paths[0].energy_j == pytest.approx(moves * flat_j_per_m + turns, rel=1e-12)
        front = plan(sc, "pareto", objectives="length,energy").extra["front_objectives"][0]
        assert front[1] == pytest.approx(moves * flat_j_per_m + turns, rel=1e-12)
        # the cell-level search (heading=False) leaves the turn out of the objective
        cell_level = search(prepare(sc), ("length", "energy"), heading=False)
        assert cell_level.extra["heading_lattice"] is False
        assert cell_level.extra["front_objectives"][0][1] == pytest.approx(moves * flat_j_per_m, rel=1e-12)


@pytest.mark.parametrize("spec", ["paper-sim:0", "paper-sim:17", "mars"])
def test_front_energy_is_energy_j_and_beats_single_paths(spec: str) -> None:
    problem = prepare(load_scenario(spec))
    front = plan(problem, "pareto", objectives=("length", "energy"))
    vec = np.array(front.extra["front_objectives"])
    points = np.array([[p.length_m, p.energy_j] for p in front.paths])
    np.testing.assert_allclose(points, vec, rtol=1e-12, atol=1e-9)
    tol = np.array(front.extra["tolerance"])
    for i, j in itertools.permutations(range(len(points)), 2):
        assert not dominates(points[i], points[j], tol), (i, j)
    best = points[:, 1].min()
    energy = plan(problem, "astar", cost="energy")
    assert energy.paths[0].energy_j == pytest.approx(best, rel=1e-12)
    for algorithm in SINGLE_PATH_ALGORITHMS:
        single = plan(problem, algorithm)
        assert best <= single.paths[0].energy_j + tol[1], algorithm


def test_cell_objectives_alone_keep_cell_states() -> None:
    problem = prepare(random_scenario(8, 8, 3))
    assert search(problem, ("length", "climb")).extra["heading_lattice"] is False
    assert search(problem, ("length", "solar", "climb")).extra["heading_lattice"] is False
    assert search(problem, ("length", "energy")).extra["heading_lattice"] is True
    forced = search(problem, ("length", "climb"), heading=True)
    plain = search(problem, ("length", "climb"))
    assert forced.extra["heading_lattice"] is True
    np.testing.assert_allclose(forced.extra["front_objectives"], plain.extra["front_objectives"], atol=1e-9)
    cell = search(problem, ("length", "energy"), heuristic="cell")
    lat = search(problem, ("length", "energy"), heuristic="lattice")
    np.testing.assert_allclose(cell.extra["front_objectives"], lat.extra["front_objectives"], atol=1e-9)


@pytest.mark.parametrize("method", ["boa", "ltmoa"])
def test_huge_epsilon_still_returns_a_path(method: str) -> None:
    problem = prepare(load_scenario("paper-sim:0"))
    for eps in (1e300, 1e308):
        out = search(problem, ("length", "energy"), epsilon=eps, method=method)
        assert len(out.paths) >= 1, eps
        assert out.extra["front_objectives"][0][0] == pytest.approx(plan(problem, "astar").paths[0].length_m)
