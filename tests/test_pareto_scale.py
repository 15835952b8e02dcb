"""Pareto at scale: the compiled backward Dijkstra against scipy's, the per-problem cache, the label
memory bound (options, error message, estimate) and ``front_on_graph`` on integer costs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.sparse as sp
from helpers import random_scenario
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

import planner.mosearch as mosearch
from planner.bare_front import front_on_graph
from planner.errors import FrontTooLarge, InputError
from planner.plan import plan, prepare
from sim.cli import main

FAST = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _scipy_heuristics(succ: np.ndarray, costs: list[np.ndarray], goal: int) -> np.ndarray:
    n = succ.shape[0]
    src, k = np.nonzero(succ >= 0)
    return np.array([dijkstra(sp.csr_matrix((c[src, k], (succ[src, k], src)), shape=(n, n)), indices=goal)
                     for c in costs])


@FAST
@given(st.integers(2, 12), st.integers(2, 12), st.integers(0, 10_000), st.floats(0.0, 0.4))
def test_backward_dijkstra_matches_scipy(rows: int, cols: int, seed: int, obstacles: float) -> None:
    sc = random_scenario(rows, cols, seed, obstacle_fraction=obstacles, relief_m=3.0, sun=None)
    problem = prepare(sc)
    succ = np.array(problem.tables.succ)
    costs = [np.array(problem.tables.objective(n), dtype=float) for n in ("length", "climb")]
    costs[1][:, ::3] = 0.0  # zero-cost moves are edges too
    ours = mosearch.backward_heuristics(succ, costs, problem.goal_index)
    ref = _scipy_heuristics(succ, costs, problem.goal_index)
    assert np.array_equal(np.isinf(ours), np.isinf(ref))
    fin = np.isfinite(ref)
    assert np.allclose(ours[fin], ref[fin], rtol=1e-12, atol=1e-9)


def test_cache_gives_the_same_front_and_is_per_setting() -> None:
    sc = random_scenario(14, 14, 3, obstacle_fraction=0.15, relief_m=5.0, sun=None)
    problem = prepare(sc)
    mosearch.clear_cache(problem)
    cold = mosearch.search(problem, ("length", "climb"))
    warm = mosearch.search(problem, ("length", "climb"))
    assert not cold.extra["cached"] and warm.extra["cached"]
    assert cold.extra["front_objectives"] == warm.extra["front_objectives"]
    other = mosearch.search(problem, ("length", "energy"))
    assert not other.extra["cached"]
    mosearch.clear_cache()
    assert not mosearch.search(problem, ("length", "climb")).extra["cached"]


def test_front_on_graph_integer_costs_match_search() -> None:
    sc = random_scenario(16, 16, 5, obstacle_fraction=0.1, relief_m=6.0, sun=None)
    problem = prepare(sc)
    succ = np.array(problem.tables.succ)
    costs = [np.rint(np.array(problem.tables.objective(n), dtype=float) * 1000) for n in ("length", "climb")]
    res = front_on_graph(succ, costs, problem.start_index, problem.goal_index, shape=(16, 16))
    v = res["vectors"]
    assert len(v) >= 1 and np.all(v == np.rint(v))
    # exact integer front: sorted by the first objective, strictly decreasing in the second
    order = np.argsort(v[:, 0], kind="stable")
    assert np.all(np.diff(v[order, 0]) > 0) and np.all(np.diff(v[order, 1]) < 0)
    assert res["kernel_bytes"] >= 8 * res["generated"] + 40 * res["open_peak"]


def test_memory_fraction_sets_the_bound(monkeypatch: pytest.MonkeyPatch) -> None:
    import planner.costmap

    monkeypatch.setattr(planner.costmap, "available_memory_bytes", lambda: 10**9)
    assert mosearch.default_max_labels(2, True, 0.5) == int(0.5 * 10**9) // mosearch.label_bytes(2, True)
    assert mosearch.default_max_labels(2, True, 0.25) * 2 <= mosearch.default_max_labels(2, True, 0.5) + 1
    sc = random_scenario(10, 10, 2, obstacle_fraction=0.0, relief_m=4.0, sun=None)
    out = plan(sc, "pareto", objectives=("length", "climb"), memory_fraction=0.1)
    assert out.extra["max_labels"] == mosearch.default_max_labels(2, True, 0.1)
    for bad in (0.0, 1.5, -1):
        with pytest.raises(InputError, match="memory_fraction"):
            plan(sc, "pareto", objectives=("length", "climb"), memory_fraction=bad)
    with pytest.raises(InputError, match="max_labels"):
        plan(sc, "pareto", objectives=("length", "climb"), max_labels=2**40)


def test_bound_error_names_the_options() -> None:
    sc = random_scenario(10, 10, 2, obstacle_fraction=0.0, relief_m=4.0, sun=None)
    with pytest.raises(FrontTooLarge) as info:
        plan(sc, "pareto", objectives=("length", "climb"), max_labels=5)
    msg = str(info.value)
    assert "\n" not in msg and "--max-labels" in msg and "--memory-fraction" in msg


def test_cli_max_labels_and_memory_fraction(capsys: pytest.CaptureFixture) -> None:
    code = main(["plan", "mars", "-a", "pareto", "--objectives", "length,climb", "--max-labels", "20", "--json"])
    out = capsys.readouterr()
    assert code == 2 and "--max-labels" in out.err
    assert "20 labels" in json.loads(out.out)["results"][0]["error"]
    code = main(["plan", "mars", "-a", "pareto", "--objectives", "length,climb", "--memory-fraction", "0.3",
                 "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and doc["results"][0]["found"]
    code = main(["plan", "mars", "-a", "astar", "--max-labels", "20"])
    assert code == 2 and "--max-labels applies to the pareto algorithm" in capsys.readouterr().err
