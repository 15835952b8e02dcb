"""The Pareto search (``pareto``): brute force on small grids, path invariants, collapse to A*,
BOA* = LTMOA* on two objectives, epsilon fronts, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from helpers import random_scenario
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from planner.errors import FrontTooLarge, InputError
from planner.mosearch import search, tolerances
from planner.objectives import path_objectives
from planner.plan import SearchProblem, plan, prepare
from planner.rover import RoverParams
from planner.scenarios import from_arrays

PAIRS = [("length", "energy"), ("length", "climb"), ("energy", "climb"), ("length", "solar")]
TRIPLES = [("length", "energy", "climb"), ("length", "climb", "solar"), ("length", "energy", "climb", "solar")]
FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
MANY = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _tol(problem: SearchProblem, names: tuple[str, ...]) -> np.ndarray:
    costs = [problem.tables.objective(n) for n in names]
    return tolerances(costs, problem.tables.succ, problem.scenario.costmap.shape)


def brute_force_front(problem: SearchProblem, names: tuple[str, ...], tol: np.ndarray) -> np.ndarray:
    """Cost vectors of the Pareto set, by enumerating every simple start-goal path.

    Costs are summed move by move in path order from the same move tables the search uses, the
    turn from the previous move added for energy.
    A partial path is abandoned once a complete path found so far is no worse in every objective
    than the partial cost plus a lower bound of the rest (per-objective Dijkstra distances to the
    goal, from scipy), so no extension of it can reach a new non-dominated vector.
    """
    table = problem.tables.succ
    succ = table.tolist()
    costs = [problem.tables.objective(n).tolist() for n in names]
    # the turn from the previous move's heading (none before the first move), for energy
    turns = [problem.tables.turn_table(n) for n in names]
    turns = [np.zeros((9, 8)).tolist() if t is None else np.vstack([t, np.zeros(8)]).tolist() for t in turns]
    start, goal = problem.start_index, problem.goal_index
    d = len(names)
    n = table.shape[0]
    src, kk = np.nonzero(table >= 0)
    rest = [
        dijkstra(sp.csr_matrix((problem.tables.objective(nm)[src, kk], (table[src, kk], src)), shape=(n, n)),
                 indices=goal).tolist()
        for nm in names
    ]
    found: list[tuple[float, ...]] = []

    def beaten(v: list[float], t: int) -> bool:
        return any(all(f[j] <= v[j] + rest[j][t] + tol[j] for j in range(d)) for f in found)

    on_path = {start}
    stack = [(start, [0.0] * d, 0, 8)]
    while stack:
        s, g, k, prev = stack.pop()
        if k == 8:
            on_path.discard(s)
            continue
        stack.append((s, g, k + 1, prev))
        t = succ[s][k]
        if t < 0 or t in on_path:
            continue
        ng = [g[j] + (costs[j][s][k] + turns[j][prev][k]) for j in range(d)]
        if rest[0][t] == np.inf or beaten(ng, t):
            continue
        if t == goal:
            found = [f for f in found if not all(ng[j] <= f[j] + tol[j] for j in range(d))]
            found.append(tuple(ng))
            continue
        on_path.add(t)
        stack.append((t, ng, 0, k))
    if start == goal:
        found = [tuple([0.0] * d)]
    return np.array(sorted(found)).reshape(-1, d)


def _front(problem: SearchProblem, names: tuple[str, ...], **kw: object) -> tuple[list, np.ndarray, dict]:
    out = search(problem, names, **kw)
    return out.paths, np.array(out.extra["front_objectives"]).reshape(-1, len(names)), out.extra


def _check_paths(problem: SearchProblem, paths: list[np.ndarray], front: np.ndarray,
                 names: tuple[str, ...], tol: np.ndarray) -> None:
    sc = problem.scenario
    passable = sc.costmap.passable
    w = problem.width
    succ = problem.tables.succ
    for p, vec in zip(paths, front, strict=True):
        assert tuple(p[0]) == sc.start and tuple(p[-1]) == sc.goal
        assert passable[p[:, 0], p[:, 1]].all()
        steps = np.diff(p, axis=0)
        assert (np.abs(steps).max(initial=1) == 1) and (np.abs(steps).sum(axis=1) > 0).all()
        for a, b in zip(p[:-1], p[1:], strict=True):
            assert (b[0] * w + b[1]) in succ[a[0] * w + a[1]]
            if not problem.corner_cutting and a[0] != b[0] and a[1] != b[1]:
                assert passable[a[0], b[1]] and passable[b[0], a[1]]
        assert len({tuple(c) for c in p}) == len(p), "path revisits a cell"
        np.testing.assert_allclose(path_objectives(p, problem.tables, names, w), vec, rtol=0, atol=10 * tol.max())
    # no path dominated by another, one path per distinct vector, sorted by the first objective
    for i in range(len(front)):
        for j in range(len(front)):
            if i != j:
                assert not np.all(front[j] <= front[i] + tol), (i, j)
    assert (np.diff(front[:, 0]) >= -tol[0]).all()


@MANY
@given(
    rows=st.integers(2, 6), cols=st.integers(2, 6), seed=st.integers(0, 10**6),
    frac=st.sampled_from([0.1, 0.2, 0.3]), names=st.sampled_from(PAIRS + TRIPLES),
    corner=st.booleans(),
)
def test_front_equals_brute_force(rows: int, cols: int, seed: int, frac: float,
                                  names: tuple[str, ...], corner: bool) -> None:
    sc = random_scenario(rows, cols, seed, obstacle_fraction=frac, relief_m=3.0)
    problem = prepare(sc, corner_cutting=corner)
    tol = _tol(problem, names)
    paths, front, extra = _front(problem, names)
    expected = brute_force_front(problem, names, tol)
    assert extra["exact"] is True
    assert front.shape == expected.shape, (front, expected)
    np.testing.assert_allclose(front, expected, rtol=0, atol=10 * tol.max())
    _check_paths(problem, paths, front, names, tol)


@FAST
@given(size=st.integers(3, 14), seed=st.integers(0, 10**6), names=st.sampled_from(PAIRS))
def test_boa_and_ltmoa_agree_on_two_objectives(size: int, seed: int, names: tuple[str, str]) -> None:
    problem = prepare(random_scenario(size, size + 1, seed, obstacle_fraction=0.2, relief_m=5.0))
    tol = _tol(problem, names)
    _, boa, e1 = _front(problem, names, method="boa")
    paths, lt, e2 = _front(problem, names, method="ltmoa")
    assert (e1["method"], e2["method"]) == ("BOA*", "LTMOA*")
    assert boa.shape == lt.shape
    np.testing.assert_allclose(boa, lt, rtol=0, atol=10 * tol.max())
    _check_paths(problem, paths, lt, names, tol)


def _dijkstra_length(problem: SearchProblem) -> float:
    succ = problem.tables.succ
    n = succ.shape[0]
    src, k = np.nonzero(succ >= 0)
    graph = sp.csr_matrix((problem.tables.length[src, k], (src, succ[src, k])), shape=(n, n))
    return float(dijkstra(graph, indices=problem.start_index)[problem.goal_index])


@pytest.mark.parametrize("names", [("length", "climb"), ("climb", "length"), ("length", "climb", "energy")])
def test_constant_objective_collapses_to_astar(names: tuple[str, ...]) -> None:
    rng = np.random.default_rng(0)  # a map whose goal is reachable (seed 3's is not)
    occ = rng.random((25, 30)) < 0.25
    occ[0, 0] = occ[-1, -1] = False
    # without turn energy, energy is proportional to length on flat ground
    sc = from_arrays("flat", occ, np.zeros((25, 30)), 1.0, slope_limit=False,
                     rover=RoverParams(turn_energy_j_per_rad=0.0))
    problem = prepare(sc)
    paths, front, _ = _front(problem, names)
    expected = _dijkstra_length(problem)
    assert np.isfinite(expected), "the test map must have a path, else the collapse is not checked"
    assert len(paths) == 1  # climb is 0 everywhere, energy is proportional to length
    j = names.index("length")
    assert front[0, j] == pytest.approx(expected, abs=1e-9)
    astar = plan(problem, "astar")
    assert astar.paths[0].length_m == pytest.approx(front[0, j], abs=1e-9)


def test_front_on_a_grid_with_a_real_trade_off() -> None:
    # A hill in the middle of an open field: the straight diagonal climbs it, detours do not.
    yy, xx = np.mgrid[0:15, 0:15].astype(float)
    elev = 6.0 * np.exp(-((yy - 7) ** 2 + (xx - 7) ** 2) / 8.0)
    sc = from_arrays("hill", np.zeros((15, 15), dtype=bool), elev, 1.0, slope_limit=False)
    problem = prepare(sc)
    names = ("length", "climb")
    paths, front, extra = _front(problem, names)
    assert len(paths) >= 3
    assert front[0, 0] == pytest.approx(14 * np.sqrt(2.0))
    assert front[-1, 1] < front[0, 1]
    assert extra["hypervolume"] > 0 and len(extra["reference_point"]) == 2
    _check_paths(problem, paths, front, names, _tol(problem, names))


@pytest.mark.parametrize("names", [("length", "climb"), ("length", "climb", "energy")])
def test_epsilon_front_covers_the_exact_one(names: tuple[str, ...]) -> None:
    sc = random_scenario(18, 18, 11, obstacle_fraction=0.15, relief_m=8.0)
    problem = prepare(sc)
    tol = _tol(problem, names)
    _, exact, _ = _front(problem, names)
    eps = 0.05
    paths, approx, extra = _front(problem, names, epsilon=eps)
    assert extra["exact"] is False and extra["epsilon"] == eps
    assert 1 <= len(approx) <= len(exact)
    for c in exact:
        ok = (approx[:, 0] <= c[0] + tol[0]) & np.all(approx[:, 1:] <= (1 + eps) * c[1:] + tol[1:], axis=1)
        assert ok.any(), c
    _check_paths(problem, paths, approx, names, tol)


def test_unreachable_goal_and_start_is_goal() -> None:
    occ = np.zeros((5, 5), dtype=bool)
    occ[2, :] = True
    sc = from_arrays("wall", occ, np.zeros((5, 5)), 1.0, slope_limit=False)
    res = plan(sc, "pareto")
    assert not res.found and res.extra["front_objectives"] == [] and res.extra["hypervolume"] == 0.0
    same = sc.with_endpoints(goal=(0, 0))
    res = plan(same, "pareto", objectives=("length", "climb", "energy"))
    assert res.found and len(res.paths) == 1 and res.extra["front_objectives"] == [[0.0, 0.0, 0.0]]


def test_result_json_has_per_path_objectives() -> None:
    res = plan(random_scenario(8, 8, 5, obstacle_fraction=0.0, relief_m=4.0), "pareto", objectives="length,energy")
    d = res.to_dict()
    assert d["objectives"] == ["length", "energy"] and d["exact"] is True
    assert d["labels_expanded"] == res.expansions > 0
    for p, vec in zip(d["paths"], d["front_objectives"], strict=True):
        assert p["objectives"] == {"length": vec[0], "energy": vec[1]}
        assert p["length_m"] == pytest.approx(vec[0])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"objectives": ("length", "bogus")}, "unknown objective 'bogus'"),
        ({"objectives": ("length",)}, "at least two objectives"),
        ({"objectives": ("length", "length")}, "distinct"),
        ({"objectives": ("length", "solar")}, "needs a sun"),
        ({"epsilon": -0.1}, "epsilon"),
        ({"max_labels": 5}, "--epsilon"),
    ],
)
def test_bad_input(kwargs: dict, match: str) -> None:
    sc = random_scenario(10, 10, 2, obstacle_fraction=0.0, relief_m=4.0, sun=None)
    with pytest.raises(InputError, match=match) as info:
        plan(sc, "pareto", **kwargs)
    assert "\n" not in str(info.value)
    if "max_labels" in kwargs:
        assert isinstance(info.value, FrontTooLarge)
