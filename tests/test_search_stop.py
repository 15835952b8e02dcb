"""Long searches run in bounded slices: Ctrl-C, a time limit and a caller's ``should_stop`` are
answered between slices; the A* workspace is reused across calls without clearing."""

from __future__ import annotations

import os
import signal
import threading

import numpy as np
import pytest
from helpers import random_scenario

from planner.astar import AStarWorkspace, run_in_slices, workspace
from planner.errors import InputError, SearchStopped
from planner.grid import move_mask, step_lengths_m, successor_mask
from planner.plan import plan, prepare
from planner.scenarios import from_arrays, mars

SINGLE = ("astar", "astar-norm", "astar-po", "astar-po-matlab")


@pytest.fixture(scope="module")
def detour():  # noqa: ANN201
    """A 360x360 map whose wall sends A* through most of the free cells (more than one slice)."""
    n = 360
    occ = np.zeros((n, n), bool)
    occ[n // 2, 2:] = True  # the gap is beside the start: A* first fills the start half
    return prepare(from_arrays("detour", occ, np.zeros((n, n)), slope_limit=False))


@pytest.fixture(scope="module")
def mars150():  # noqa: ANN201
    return prepare(mars(shape=(150, 150)))


def test_run_in_slices_checks_between_slices() -> None:
    calls: list[int] = []

    def step(budget: int) -> tuple[bool, int]:
        calls.append(budget)
        return len(calls) == 5, 10 * len(calls)

    run_in_slices(step, "x")
    assert len(calls) == 5
    calls.clear()
    with pytest.raises(SearchStopped) as info:
        run_in_slices(step, "x", should_stop=lambda: len(calls) >= 2)
    assert info.value.reason == "stopped" and info.value.expansions == 20 and len(calls) == 2
    assert isinstance(info.value, InputError)


@pytest.mark.parametrize("algorithm", SINGLE)
def test_should_stop_ends_a_long_search(algorithm: str, detour, mars150) -> None:  # noqa: ANN001
    problem = detour if algorithm == "astar" else mars150
    asked: list[int] = []
    with pytest.raises(SearchStopped) as info:
        plan(problem, algorithm, should_stop=lambda: asked.append(1) or True)
    assert len(asked) == 1 and info.value.reason == "stopped" and info.value.expansions > 0
    assert algorithm in str(info.value)
    # the same problem searches normally afterwards (the A* workspace's stamps move on)
    full = plan(problem, algorithm)
    assert full.found and full.expansions > info.value.expansions
    assert plan(problem, algorithm).paths[0].cells == full.paths[0].cells


def test_should_stop_is_asked_repeatedly_and_never_after_the_end(detour) -> None:  # noqa: ANN001
    asked: list[int] = []
    res = plan(detour, "astar", should_stop=lambda: asked.append(1) and False)
    assert res.found and res.expansions == plan(detour, "astar").expansions and len(asked) >= 1


def test_time_limit_stops_with_the_expansions_so_far(mars150) -> None:  # noqa: ANN001
    with pytest.raises(SearchStopped) as info:
        plan(mars150, "astar-po", time_limit_s=1e-6)
    assert info.value.reason == "time limit" and info.value.expansions > 0
    assert "time limit" in str(info.value)


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), float("inf"), "1", True])
def test_bad_time_limit_is_input_error(bad, mars150) -> None:  # noqa: ANN001
    for algorithm in SINGLE:
        with pytest.raises(InputError, match="time limit"):
            plan(mars150, algorithm, time_limit_s=bad)


def test_should_stop_must_be_callable(mars150) -> None:  # noqa: ANN001
    with pytest.raises(InputError, match="callable"):
        plan(mars150, "astar", should_stop=1)


def test_ctrl_c_interrupts_between_slices(mars150) -> None:  # noqa: ANN001
    """A real SIGINT during a long search raises KeyboardInterrupt out of plan()."""
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signals reach the main thread only")
    asked: list[int] = []
    timer = threading.Timer(0.02, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            for _ in range(1000):  # until the signal lands (a search alone may be quick here)
                plan(mars150, "astar-po", should_stop=lambda: asked.append(1) and False)
    finally:
        timer.cancel()


def test_workspace_reuse_equals_a_fresh_workspace() -> None:
    rng = np.random.default_rng(3)
    problem = prepare(random_scenario(40, 50, 3, 0.3), corner_cutting=False)
    ws = workspace(problem)
    assert workspace(problem) is ws
    step = step_lengths_m(1.0)
    free = np.flatnonzero(problem.scenario.costmap.passable.ravel())
    for _ in range(30):
        s, g = (int(v) for v in rng.choice(free, 2))
        fresh = AStarWorkspace(successor_mask(problem.tables.succ), problem.width).run(s, g, step, 1.0)
        again = ws.run(s, g, step, 1.0)
        assert np.array_equal(fresh[0], again[0]) and fresh[1] == again[1]


def test_move_mask_matches_successor_table() -> None:
    problem = prepare(random_scenario(9, 11, 5, 0.3), corner_cutting=False)
    mask = successor_mask(problem.tables.succ)
    bits = (mask[:, None] >> np.arange(8)) & 1
    assert np.array_equal(bits.astype(bool), problem.tables.succ >= 0)
    assert np.array_equal(move_mask(problem.scenario.costmap.passable), mask)  # the same rules
