"""D* Lite against fresh A* on the same belief: first plans, random move/change sequences, counts."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import random_scenario
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.dstar_lite import DStarLite, DStarResult
from planner.errors import InputError
from planner.plan import plan, prepare
from planner.scenarios import from_arrays
from planner.terrain import random_obstacles

grids = st.tuples(st.integers(2, 12), st.integers(2, 12), st.integers(0, 10**6),
                  st.floats(0.0, 0.45), st.booleans())
FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
cell_changes = st.lists(st.tuples(st.integers(0, 11), st.integers(0, 11), st.booleans()), max_size=6)
# one operation: advance along the current path by 0..4 cells, change some cells, maybe wall the goal in
operations = st.lists(st.tuples(st.integers(0, 4), cell_changes, st.integers(0, 9)), min_size=1, max_size=8)


def astar_length(passable: np.ndarray, start: tuple[int, int], goal: tuple[int, int], corner: bool) -> float | None:
    """Length of a fresh ``astar`` plan on the belief (project API), None when unreachable."""
    sc = from_arrays("belief", ~passable, np.zeros(passable.shape), 1.0, start=start, goal=goal,
                     slope_limit=False)
    res = plan(prepare(sc, corner_cutting=corner), "astar")
    return res.paths[0].length_m if res.found else None


def check_path(res: DStarResult, passable: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
               corner: bool) -> None:
    """Path invariants: endpoints, unit moves, free cells, corner rule, reported length."""
    cells = res.cells
    assert cells.dtype == np.int64 and cells.ndim == 2 and cells.shape[1] == 2
    assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
    assert passable[cells[:, 0], cells[:, 1]].all()
    steps = np.diff(cells, axis=0)
    assert (np.abs(steps).max(axis=1) == 1).all() if len(steps) else True
    if not corner:
        diag = (steps != 0).all(axis=1)
        for (r, c), (dr, dc) in zip(cells[:-1][diag], steps[diag], strict=True):
            assert passable[r + dr, c] and passable[r, c + dc]
    assert res.length_m == pytest.approx(float(np.hypot(steps[:, 0], steps[:, 1]).sum()))


def agrees_with_astar(res: DStarResult, passable: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
                      corner: bool) -> None:
    ref = astar_length(passable, start, goal, corner) if passable[goal] else None
    assert res.found == (ref is not None)
    if ref is None:
        assert res.cells.shape == (0, 2) and res.length_m == np.inf
        return
    check_path(res, passable, start, goal, corner)
    assert res.length_m == pytest.approx(ref, rel=1e-12, abs=1e-9)


@FAST
@given(grids)
def test_first_plan_equals_astar(params: tuple) -> None:
    rows, cols, seed, frac, corner = params
    sc = random_scenario(rows, cols, seed, frac)
    passable = sc.costmap.passable
    d = DStarLite(passable, 1.0, sc.goal, sc.start, corner_cutting=corner)
    res = d.compute()
    agrees_with_astar(res, passable, sc.start, sc.goal, corner)
    assert d.expansions == res.expansions


@FAST
@given(grids, operations)
def test_moves_and_changes_match_fresh_astar(params: tuple, ops: list) -> None:
    rows, cols, seed, frac, corner = params
    sc = random_scenario(rows, cols, seed, frac)
    belief = sc.costmap.passable.copy()
    goal = sc.goal
    d = DStarLite(belief, 1.0, goal, sc.start, corner_cutting=corner)
    res = d.compute()
    agrees_with_astar(res, belief, d.start, goal, corner)
    total = res.expansions
    for advance, changes, wall in ops:
        if res.found and advance:
            d.move_start(tuple(res.cells[min(advance, len(res.cells) - 1)]))
        start = d.start
        cells = [(r % rows, c % cols) for r, c, _ in changes]
        values = [v for *_, v in changes]
        if wall == 0:  # wall the goal in: every neighbour blocked
            ring = [(goal[0] + dr, goal[1] + dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]
            ring = [(r, c) for r, c in ring if 0 <= r < rows and 0 <= c < cols]
            cells += ring
            values += [False] * len(ring)
        keep = [i for i, cell in enumerate(cells) if cell != start]  # the rover's own cell stays free
        cells = [cells[i] for i in keep]
        values = [values[i] for i in keep]
        for (r, c), v in zip(cells, values, strict=True):
            belief[r, c] = v
        d.update_cells(np.array(cells, dtype=np.int64).reshape(-1, 2), np.array(values, dtype=bool))
        assert np.array_equal(d.passable, belief)
        res = d.compute()
        total += res.expansions
        agrees_with_astar(res, belief, start, goal, corner)
    assert d.expansions == total


def test_walling_the_goal_in_and_opening_it_again() -> None:
    free = np.ones((7, 7), dtype=bool)
    d = DStarLite(free, 0.5, goal=(3, 3), start=(0, 0))
    assert d.compute().length_m == pytest.approx(3 * 0.5 * np.sqrt(2))
    ring = np.array([(3 + dr, 3 + dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc])
    assert d.update_cells(ring, False) == 8
    res = d.compute()
    assert not res.found and res.cells.shape == (0, 2) and res.length_m == np.inf
    belief = free.copy()
    belief[ring[:, 0], ring[:, 1]] = False
    assert astar_length(belief, (0, 0), (3, 3), False) is None
    d.move_start((0, 1))
    assert not d.compute().found
    d.update_cells([2, 3], True)  # one (row, col) pair
    res = d.compute()
    assert res.found and tuple(res.cells[-2]) == (2, 3)
    assert res.length_m == pytest.approx(0.5 * (3 + np.sqrt(2)))  # the corner rule forbids (1, 2) -> (2, 3)
    belief[2, 3] = True
    assert res.length_m == pytest.approx(0.5 * astar_length(belief, (0, 1), (3, 3), False))


def test_blocked_goal_or_start_is_unreachable() -> None:
    d = DStarLite(np.ones((4, 4), dtype=bool), 1.0, goal=(3, 3), start=(0, 0))
    d.update_cells([[3, 3]], [False])
    assert not d.compute().found
    d.update_cells([[3, 3]], [True])
    d.update_cells([[0, 0]], [False])
    assert not d.compute().found
    d.update_cells([[0, 0]], [True])
    assert d.compute().length_m == pytest.approx(3 * np.sqrt(2))


def test_start_equals_goal() -> None:
    d = DStarLite(np.ones((3, 3), dtype=bool), 1.0, goal=(1, 1), start=(1, 1))
    res = d.compute()
    assert res.found and res.cells.tolist() == [[1, 1]] and res.length_m == 0.0


@pytest.mark.parametrize("corner", [False, True])
def test_corner_rule_follows_a_side_cell(corner: bool) -> None:
    d = DStarLite(np.ones((2, 2), dtype=bool), 1.0, goal=(1, 1), start=(0, 0), corner_cutting=corner)
    assert d.compute().cells.tolist() == [[0, 0], [1, 1]]
    d.update_cells([[0, 1]], False)  # a side cell of the diagonal, not an end of it
    res = d.compute()
    assert res.cells.tolist() == ([[0, 0], [1, 1]] if corner else [[0, 0], [1, 0], [1, 1]])
    d.update_cells([[0, 1]], True)
    assert d.compute().cells.tolist() == [[0, 0], [1, 1]]


def test_key_modifier_grows_by_the_heuristic_distance_moved() -> None:
    d = DStarLite(np.ones((6, 6), dtype=bool), 2.0, goal=(5, 5), start=(0, 0))
    d.compute()
    d.move_start((1, 1))
    d.move_start((1, 3))  # once per batch: h((0, 0), (1, 3)) = 3 + (sqrt 2 - 1) cells
    assert d.km == 0.0
    d.update_cells([[4, 4]], False)
    assert d.km == pytest.approx(2.0 * (3 + np.sqrt(2) - 1))
    res = d.compute()
    assert tuple(res.cells[0]) == (1, 3) and d.km == pytest.approx(2.0 * (3 + np.sqrt(2) - 1))


def test_many_updates_on_a_tiny_grid_compact_the_heap() -> None:
    free = np.ones((3, 4), dtype=bool)
    d = DStarLite(free, 1.0, goal=(2, 3), start=(0, 0))
    rng = np.random.default_rng(1)
    for _ in range(300):  # far more pushes than the heap's 2 x 12 + 16 slots
        cell = (int(rng.integers(0, 3)), int(rng.integers(0, 4)))
        if cell == (0, 0):
            continue
        free[cell] = not free[cell]
        d.update_cells([cell], free[cell])
        agrees_with_astar(d.compute(), free, (0, 0), (2, 3), False)


def test_incremental_repair_expands_far_fewer_than_a_fresh_search() -> None:
    n = 150
    occ = random_obstacles((n, n), 0.2, np.random.default_rng(3), (0, 0), (n - 1, n - 1))
    passable = ~occ
    d = DStarLite(passable, 1.0, goal=(n - 1, n - 1), start=(0, 0))
    path = d.compute().cells
    fresh_first = d.expansions
    here = tuple(path[20])
    d.move_start(here)
    ahead = path[23:26]  # the rover sees rocks a few cells ahead on its path
    d.update_cells(ahead, False)
    passable[ahead[:, 0], ahead[:, 1]] = False
    res = d.compute()
    sc = from_arrays("b", ~passable, np.zeros((n, n)), 1.0, start=here, goal=(n - 1, n - 1), slope_limit=False)
    fresh = plan(prepare(sc), "astar")
    assert res.length_m == pytest.approx(fresh.paths[0].length_m)
    scratch = DStarLite(passable, 1.0, goal=(n - 1, n - 1), start=here).compute()
    assert res.expansions * 5 < fresh.expansions
    assert res.expansions * 5 < scratch.expansions
    assert res.expansions * 5 < fresh_first


def test_bad_input() -> None:
    free = np.ones((3, 3), dtype=bool)
    with pytest.raises(InputError, match="2-D"):
        DStarLite(np.ones(3, dtype=bool), 1.0, (0, 0), (1, 1))
    with pytest.raises(InputError, match="cell size"):
        DStarLite(free, 0.0, (0, 0), (1, 1))
    with pytest.raises(InputError, match="goal"):
        DStarLite(free, 1.0, (3, 0), (1, 1))
    d = DStarLite(free, 1.0, (0, 0), (1, 1))
    with pytest.raises(InputError, match="outside"):
        d.update_cells([[0, 3]], False)
    with pytest.raises(InputError, match="value"):
        d.update_cells([[0, 1], [0, 2]], [False, True, True])
    with pytest.raises(InputError, match="start"):
        d.move_start((-1, 0))
    assert d.update_cells(np.empty((0, 2), dtype=np.int64), False) == 0


def test_ties_that_floats_would_break() -> None:
    # In floating point the start's key (summed from the goal) was one ulp below the key of a cell
    # that ties with it, so the search stopped before repairing the path around (3, 2).
    free = np.ones((5, 4), dtype=bool)
    d = DStarLite(free, 1.0, goal=(4, 3), start=(0, 0))
    d.compute()
    d.update_cells([[3, 2]], False)
    free[3, 2] = False
    agrees_with_astar(d.compute(), free, (0, 0), (4, 3), False)
