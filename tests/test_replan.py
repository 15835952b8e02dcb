"""Replanning on the belief map: D* Lite against fresh A*, the paper's rules, pareto choice rules."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import random_scenario
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from planner.costmap import Costmap
from planner.errors import InputError
from planner.objectives import path_metrics
from planner.plan import plan, prepare
from planner.replan import (
    ALGORITHMS,
    UNREACHABLE,
    Replanner,
    ReplanResult,
    cost_changed,
    path_energy_j,
    plan_with_obstacles,
    remaining_blocked,
)
from planner.replan_rules import BeliefBuilder, choose_nearest
from planner.scenarios import Scenario, from_arrays, mars

FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def rebuilt(sc: Scenario, blocked: np.ndarray, elevation_m: np.ndarray, start: tuple[int, int]) -> Scenario:
    """The scenario rebuilt from a belief, the slow obvious way."""
    cm = Costmap(sc.costmap.cell_size_m, blocked, elevation_m, max_slope_deg=None)
    return dataclasses.replace(sc, costmap=cm, start=start)


def check_path(res: ReplanResult, blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
               corner: bool = False) -> None:
    """Path invariants: endpoints, one cell per move, no blocked cell, corner rule, metrics agree."""
    assert res.found and res.reason == ""
    cells = res.cells
    assert cells.dtype == np.int64 and cells.ndim == 2 and cells.shape[1] == 2
    assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
    assert not blocked[cells[:, 0], cells[:, 1]].any()
    steps = np.diff(cells, axis=0)
    assert (np.abs(steps).max(axis=1) == 1).all() if len(steps) else True
    assert not remaining_blocked(cells, blocked, corner)
    assert res.metrics is not None and res.metrics.cells == tuple(map(tuple, cells.tolist()))


# ------------------------------------------------------------------ D* Lite vs fresh A*

cell_changes = st.lists(st.tuples(st.integers(0, 11), st.integers(0, 11), st.booleans()), max_size=6)
# one operation: advance along the current path by 0..4 cells, change some cells, maybe wall the goal in
operations = st.lists(st.tuples(st.integers(0, 4), cell_changes, st.integers(0, 7)), min_size=1, max_size=8)


@FAST
@given(st.integers(3, 12), st.integers(3, 12), st.integers(0, 10**6), st.floats(0.0, 0.4), operations)
def test_dstar_replans_equal_fresh_astar(rows: int, cols: int, seed: int, frac: float, ops: list) -> None:
    sc = random_scenario(rows, cols, seed, frac)
    rp = Replanner(sc, "astar")
    first = rp.initial()
    blocked = ~sc.costmap.passable
    path, here = (first.cells, sc.start) if first.found else (np.zeros((0, 2), np.int64), sc.start)
    goal = sc.goal
    for advance, changes, wall in ops:
        if len(path):
            here = tuple(int(v) for v in path[min(advance, len(path) - 1)])
        blocked = blocked.copy()
        for r, c, value in changes:
            if r < rows and c < cols:
                blocked[r, c] = value
        if wall == 0:  # wall the goal in: every neighbour blocked
            blocked[max(goal[0] - 1, 0):goal[0] + 2, max(goal[1] - 1, 0):goal[1] + 2] = True
            blocked[goal] = False
        res = rp.replan(here, blocked)
        fresh = None
        if not blocked[here] and not blocked[goal]:
            fresh = plan(rebuilt(sc, blocked, sc.costmap.elevation_m, here), "astar")
        if fresh is not None and fresh.found:
            check_path(res, blocked, here, goal)
            assert res.metrics.length_m == pytest.approx(fresh.paths[0].length_m, rel=1e-12, abs=1e-12)
            path = res.cells
        else:
            assert not res.found and len(res.cells) == 0 and res.metrics is None
            if blocked[here]:
                assert "current cell" in res.reason
            elif blocked[goal]:
                assert "goal" in res.reason and "blocked" in res.reason
            else:
                assert res.reason == UNREACHABLE
            event(f"not found: {res.reason.split(' (')[0]}")
            path = np.zeros((0, 2), np.int64)
    assert rp.replans == len(ops)


# ------------------------------------------------------------------ a corridor map

def corridor() -> Scenario:
    """9 x 11 cells, a wall down column 5 with a near gap (row 3) and a far gap (row 8)."""
    occ = np.zeros((9, 11), dtype=bool)
    occ[:, 5] = True
    occ[3, 5] = occ[8, 5] = False
    rng = np.random.default_rng(1)
    elev = rng.random(occ.shape) * 0.5
    return from_arrays("corridor", occ, elev, 1.0, start=(4, 0), goal=(4, 10), slope_limit=False,
                       sun=random_scenario(2, 2, 0).sun)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_blocked_corridor_forces_detour(algorithm: str) -> None:
    sc = corridor()
    rp = Replanner(sc, algorithm)
    first = rp.initial()
    check_path(first, ~sc.costmap.passable, sc.start, sc.goal)
    assert (3, 5) in first.metrics.cells
    here = tuple(int(v) for v in first.cells[2])
    blocked = ~sc.costmap.passable
    blocked[3, 5] = True
    assert remaining_blocked(first.cells[2:], blocked)
    res = rp.replan(here, blocked)
    check_path(res, blocked, here, sc.goal)
    assert (8, 5) in res.metrics.cells and (3, 5) not in res.metrics.cells


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_goal_walled_in_is_not_found_with_reason(algorithm: str) -> None:
    sc = corridor()
    rp = Replanner(sc, algorithm)
    rp.initial()
    blocked = ~sc.costmap.passable
    blocked[3, 5] = blocked[8, 5] = True
    res = rp.replan(sc.start, blocked)
    assert not res.found and res.reason == UNREACHABLE and res.cells.shape == (0, 2) and res.metrics is None
    blocked[sc.goal] = True
    assert "goal (4, 10) is blocked" in rp.replan(sc.start, blocked).reason
    blocked[sc.goal] = False
    blocked[3, 5] = False  # reopened: found again, from a fresh state as from a repaired one
    check_path(rp.replan(sc.start, blocked), blocked, sc.start, sc.goal)
    blocked[4, 1] = True
    assert "current cell (4, 1) is blocked" in rp.replan((4, 1), blocked).reason


# ------------------------------------------------------------------ the paper's rules and pareto, fresh

@pytest.mark.parametrize("algorithm", ["astar-norm", "astar-po", "pareto"])
@pytest.mark.parametrize("cache", [True, False])
def test_replans_equal_plan_on_rebuilt_scenario(algorithm: str, cache: bool) -> None:
    sc = random_scenario(14, 16, 5, 0.2)
    rng = np.random.default_rng(3)
    rp = Replanner(sc, algorithm, cache=cache)
    res = rp.initial()
    ref = plan(sc, algorithm)
    assert res.cells.tolist() == [list(c) for c in ref.paths[0 if algorithm != "pareto" else res.chosen_index].cells]
    blocked = ~sc.costmap.passable
    elev = sc.costmap.elevation_m
    for step in range(4):
        here = tuple(int(v) for v in res.cells[min(2, len(res.cells) - 1)])
        blocked = blocked | (rng.random(blocked.shape) < 0.04)
        blocked[here] = blocked[sc.goal] = False
        if step == 2:  # the sensor corrects the elevation: tables rebuilt
            elev = elev + rng.normal(0.0, 0.3, elev.shape)
        res = rp.replan(here, blocked, elev)
        fresh = plan(rebuilt(sc, blocked, elev, here), algorithm)
        if not fresh.found:
            assert not res.found and res.reason == UNREACHABLE
            break
        check_path(res, blocked, here, sc.goal)
        assert res.expansions == fresh.expansions
        assert [m.cells for m in (res.front or (res.metrics,))] == [m.cells for m in fresh.paths]
        if algorithm == "pareto":
            assert np.array_equal(res.front_objectives, np.array(fresh.extra["front_objectives"]))
            assert res.front_size == len(fresh.paths)
    assert rp.builder.builds == (2 if cache else rp.replans)


def test_prepared_problem_as_source() -> None:
    sc = random_scenario(10, 10, 8, 0.2)
    problem = prepare(sc)
    for algorithm in ALGORITHMS:
        res = Replanner(problem, algorithm).initial()
        ref = plan(problem, algorithm)
        assert res.found and res.metrics == ref.paths[res.chosen_index or 0] and res.build_time_s == 0.0


def test_belief_tables_equal_prepare_on_allowed_moves() -> None:
    sc = random_scenario(12, 13, 9, 0.3)
    blocked = np.random.default_rng(0).random(sc.costmap.shape) < 0.3
    blocked[sc.start] = blocked[sc.goal] = False
    fast = BeliefBuilder(sc).problem(blocked, sc.costmap.elevation_m, sc.start).tables
    slow = prepare(rebuilt(sc, blocked, sc.costmap.elevation_m, sc.start)).tables
    ok = slow.succ >= 0
    assert np.array_equal(fast.succ, slow.succ)
    for name in ("length", "energy", "climb", "incidence", "solar"):
        assert np.array_equal(getattr(fast, name)[ok], getattr(slow, name)[ok])


def test_pareto_min_energy_rule_each_replan() -> None:
    sc = random_scenario(14, 14, 11, 0.15, relief_m=4.0)
    rp = Replanner(sc, "pareto", objectives=("length", "energy"))
    res = rp.initial()
    blocked = ~sc.costmap.passable
    rng = np.random.default_rng(2)
    for _ in range(3):
        assert res.chosen_index == int(np.argmin([m.energy_j for m in res.front]))
        assert res.metrics is res.front[res.chosen_index] and res.front_size == len(res.front)
        here = tuple(int(v) for v in res.cells[min(3, len(res.cells) - 1)])
        blocked = blocked | (rng.random(blocked.shape) < 0.03)
        blocked[here] = blocked[sc.goal] = False
        res = rp.replan(here, blocked)
        if not res.found:
            break


def test_pareto_nearest_keeps_the_original_choice_when_nothing_changed() -> None:
    sc = random_scenario(14, 14, 4, 0.1, relief_m=4.0)
    rp = Replanner(sc, "pareto", choice="nearest")
    first = rp.initial()
    assert first.chosen_index == int(np.argmin([m.energy_j for m in first.front]))
    anchor = first.front_objectives[first.chosen_index]
    ranges = np.ptp(first.front_objectives, axis=0)
    same = rp.replan(sc.start, ~sc.costmap.passable)  # nothing learnt: the same choice
    assert same.chosen_index == first.chosen_index and np.array_equal(same.cells, first.cells)
    here = tuple(int(v) for v in first.cells[len(first.cells) // 2])
    tail = rp.replan(here, ~sc.costmap.passable)  # halfway, nothing learnt: spent + tail = the choice
    spent = first.front_objectives[first.chosen_index] - tail.front_objectives[tail.chosen_index]
    assert tail.chosen_index == choose_nearest(spent + tail.front_objectives, anchor, ranges)
    assert np.allclose(spent + tail.front_objectives[tail.chosen_index], anchor, rtol=1e-9)


# ------------------------------------------------------------------ plan_with_obstacles, triggers, input

@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_plan_with_obstacles_avoids_every_hazard(algorithm: str) -> None:
    sc = mars()
    rng = np.random.default_rng(7)
    hazards = rng.random(sc.costmap.shape) < 0.03
    hazards[sc.start] = hazards[sc.goal] = False
    res = plan_with_obstacles(sc, algorithm, hazards, keep_map_obstacles=True)
    blocked = hazards | ~sc.costmap.passable
    check_path(res, blocked, sc.start, sc.goal)
    assert not hazards[res.cells[:, 0], res.cells[:, 1]].any()
    same = Replanner(sc, algorithm)
    same.initial()
    other = same.replan(sc.start, blocked)
    if algorithm == "astar":  # D* Lite may break ties differently from A*, never the length
        assert other.metrics.length_m == pytest.approx(res.metrics.length_m, rel=1e-12)
    else:  # the same code, so the same path
        assert np.array_equal(other.cells, res.cells)
    here = tuple(int(v) for v in res.cells[10])
    mid = plan_with_obstacles(sc, algorithm, blocked, start=here)
    check_path(mid, blocked, here, sc.goal)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_same_inputs_same_outputs(algorithm: str) -> None:
    sc = random_scenario(12, 12, 21, 0.2)
    rng = np.random.default_rng(5)
    masks = [(~sc.costmap.passable) | (rng.random(sc.costmap.shape) < 0.05 * i) for i in range(1, 4)]
    runs = []
    for _ in range(2):
        rp = Replanner(sc, algorithm)
        out = [rp.initial()]
        for m in masks:
            m = m.copy()
            m[sc.start] = m[sc.goal] = False
            out.append(rp.replan(sc.start, m))
        runs.append([(r.found, r.reason, r.cells.tolist(), r.expansions, r.chosen_index) for r in out])
    assert runs[0] == runs[1]


def test_triggers() -> None:
    blocked = np.zeros((4, 4), dtype=bool)
    path = np.array([[0, 0], [1, 1], [2, 2], [3, 3]])
    assert not remaining_blocked(path, blocked)
    blocked[1, 2] = True  # side cell of the diagonal (1,1) -> (2,2)
    assert remaining_blocked(path, blocked) and not remaining_blocked(path, blocked, corner_cutting=True)
    blocked[2, 2] = True
    assert remaining_blocked(path, blocked, corner_cutting=True)
    assert not remaining_blocked(np.zeros((0, 2), np.int64), blocked)

    sc = random_scenario(10, 10, 3, 0.0)
    res = plan(sc, "astar")
    cells = np.array(res.paths[0].cells)
    e = path_energy_j(cells, sc.costmap.elevation_m, 1.0, sc.rover, sc.gravity_mps2)
    assert e == pytest.approx(res.paths[0].energy_j, rel=1e-12)
    assert not cost_changed(cells, sc.costmap.elevation_m, e, sc)
    assert not cost_changed(cells, sc.costmap.elevation_m, e * 1.2, sc)
    assert cost_changed(cells, sc.costmap.elevation_m, e * 1.5, sc)
    assert cost_changed(cells, sc.costmap.elevation_m, e * 1.1, sc, threshold=0.05)
    steeper = sc.costmap.elevation_m + np.arange(10)[None, :] * 1.0
    assert cost_changed(cells, steeper, e, sc)
    cm = Costmap(1.0, np.zeros((10, 10), bool), steeper)
    assert path_energy_j(cells, steeper, 1.0, sc.rover, sc.gravity_mps2) == pytest.approx(
        path_metrics(cells, cm, sc.rover, sc.sun, sc.gravity_mps2).energy_j, rel=1e-12)


def test_bad_input() -> None:
    sc = corridor()
    with pytest.raises(InputError, match="choice"):
        Replanner(sc, "pareto", choice="best")
    with pytest.raises(InputError, match="replanning supports"):
        Replanner(sc, "astar-po-matlab")
    with pytest.raises(InputError, match="unknown algorithm"):
        plan_with_obstacles(sc, "dijkstra", np.zeros((9, 11), bool))
    with pytest.raises(InputError, match="nearest"):
        plan_with_obstacles(sc, "pareto", np.zeros((9, 11), bool), choice="nearest")
    rp = Replanner(sc, "astar-po")
    with pytest.raises(InputError, match="shape"):
        rp.replan(sc.start, np.zeros((3, 3), bool))
    with pytest.raises(InputError, match="booleans"):
        rp.replan(sc.start, np.zeros((9, 11)))
    with pytest.raises(InputError, match="outside"):
        rp.replan((20, 0), np.zeros((9, 11), bool))
    with pytest.raises(InputError, match="elevation_m"):
        rp.replan(sc.start, np.zeros((9, 11), bool), np.zeros((2, 2)))
    blocked = np.zeros((9, 11), bool)
    res = rp.replan(sc.start, blocked)  # replan before initial(): initial() runs first
    check_path(res, blocked, sc.start, sc.goal)
    with pytest.raises(ValueError):
        res.cells[0, 0] = 1
    assert res.to_dict()["found"] is True
