"""``astar-po`` on the box kernel (:mod:`planner.po_box`: the open list and the front's maxima, no
front) and its hand-over to the front kernel, against recomputing the front and the normalisation
from scratch at every expansion."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import random_scenario

from planner.astar_po import MODE_NORM, MODE_PO, kernel_inputs, pareto_front, reference_kernel
from planner.grid import neighbour_table
from planner.plan import prepare
from planner.po_box import _box_argmin
from planner.po_flat import BOX_UNTIL, FlatSearch
from planner.po_reference import kernel_arrays

#: Open-list sizes at which the searches below hand over to the front kernel (never, at once, early),
#: from which the box kernel checks cells through its tiles (the planner's, from the start, early), and
#: from which its selection goes through the queue of next choices (the planner's, early, with a tiny window
#: or two entries), and with tiles of a few cells (the grids below fit in one of the planner's), its queue
#: filled from them always or now and then.
HAND_OVER = ({"box_until": 10**9}, {"box_until": 1}, {"box_until": 7},
             {"box_until": 10**9, "box_tiles_from": 1}, {"box_until": 10**9, "box_tiles_from": 6},
             {"box_until": 40, "box_tiles_from": 3},
             {"box_until": 10**9, "queue_from": 2}, {"box_until": 10**9, "box_tiles_from": 6, "queue_from": 5},
             {"box_until": 10**9, "queue_from": 2, "scan_window": 1e-9},
             {"box_until": 10**9, "queue_from": 2, "queue_cap": 2},
             {"box_until": 10**9, "box_tiles_from": 1, "queue_from": 2, "tile_side": 3, "fill_retry": 0},
             {"box_until": 10**9, "box_tiles_from": 6, "queue_from": 5, "queue_cap": 4, "tile_side": 2},
             {"box_until": 10**9, "box_tiles_from": 4, "queue_from": 3, "tile_side": 4, "fill_retry": 3})


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("corner", [False, True])
def test_box_searches_equal_the_scratch_kernel(seed: int, corner: bool) -> None:
    """Same expansions and path as the reference, on solar random grids, on the box kernel alone and
    handing over to the front kernel at several points."""
    rows, cols = 10 + 3 * seed, 29 - 2 * seed
    problem = prepare(random_scenario(rows, cols, 500 + seed, 0.1 + 0.03 * seed), corner_cutting=corner)
    args = kernel_inputs(problem)
    ref = reference_kernel(*args, MODE_PO, False)
    for options in HAND_OVER:
        path, expansions = FlatSearch(*args, MODE_PO, **options).run_to_end()
        assert expansions == ref[1] and np.array_equal(path, ref[0]), options


def test_coarse_criteria_with_many_ties_keep_the_reference_choices() -> None:
    """Small integer criteria make exact ties at the smallest sum common, between a cell and one it
    dominates too (a criterion whose span on the front is zero does not count): the box kernel must
    still choose among front cells only (a development variant without its tie rule fails here at
    the second search)."""
    rng = np.random.default_rng(5)
    for t in range(150):
        rows, cols = (int(v) for v in rng.integers(3, 14, 2))
        free = rng.random((rows, cols)) > rng.uniform(0, 0.3)
        free[0, 0] = free[-1, -1] = True
        n = rows * cols
        h = rng.integers(0, 4, n).astype(float)
        e = rng.integers(0, 3, n).astype(float) * (1e-310 if t % 5 == 0 else 1.0)  # also spans too small to invert
        s_in = rng.integers(0, 3, (n, 8)).astype(float)
        step = np.ones(8) if t % 2 else np.array([1, 1, 1, 1, 2, 2, 2, 2.0])
        args = (*kernel_arrays(neighbour_table(free), step, h, e, s_in), bool(t % 3), 0, n - 1)
        ref = reference_kernel(*args, MODE_PO, False)
        for options in HAND_OVER:
            path, expansions = FlatSearch(*args, MODE_PO, **options).run_to_end()
            assert expansions == ref[1] and np.array_equal(path, ref[0]), (t, options)


def test_a_dominated_cell_tied_at_the_smallest_sum_is_not_chosen() -> None:
    """Two open cells with equal sums: the earlier one is dominated (worse only in ``e``, whose span
    over the front is zero, so it counts for neither), so the later one is the front's choice."""
    x = np.array([[0.5, 0.5], [0.5, 0.5], [1.0, 0.0], [0.0, 0.0]])  # columns: the pool's members
    pord = np.array([0, 1], np.int64)  # the dominated member entered first
    fr = np.array([[0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0]])  # open minima, front maxima
    assert _box_argmin(x, pord, 2, fr, np.empty(2), np.inf, False) == 1
    x[2, 0] = 0.0  # now equal vectors: neither dominates, the earlier entry wins
    assert _box_argmin(x, pord, 2, fr, np.empty(2), np.inf, False) == 0


def test_the_hand_over_builds_the_front_of_the_open_list() -> None:
    """Past ``box_until`` open cells the search goes on with the front kernel, whose pool is then
    exactly the non-dominated open cells; the path is the box kernel's alone."""
    problem = prepare(random_scenario(40, 40, 3, 0.15), corner_cutting=False)
    args = kernel_inputs(problem)
    run = FlatSearch(*args, MODE_PO, box_until=60)
    while run.box_until and not run.advance(1)[0]:
        pass
    assert run.box_until == 0 and run.ints[0] > 60  # handed over
    open_cells = np.flatnonzero(run.state == 1)
    assert len(open_cells) == run.ints[0]
    front = set(open_cells[pareto_front(run.cn[open_cells])].tolist())
    assert set(run.pid[: run.ints[3]].tolist()) == front
    assert all(run.pos[c] == -1 for c in set(open_cells.tolist()) - front)  # listed under a dominator
    path, expansions = run.run_to_end()
    alone = FlatSearch(*args, MODE_PO, box_until=10**9).run_to_end()
    assert expansions == alone[1] and np.array_equal(path, alone[0])


def test_the_planner_runs_astar_po_on_the_box_kernel_and_astar_norm_never() -> None:
    """The planner's defaults: ``astar-po`` on the box kernel (on a map smaller than ``BOX_UNTIL``
    throughout, with the front kernel's search), ``astar-norm`` on its own pool only."""
    problem = prepare(random_scenario(30, 30, 1, 0.2), corner_cutting=False)
    args = kernel_inputs(problem)
    run = FlatSearch(*args, MODE_PO)
    assert run.box_until == BOX_UNTIL and len(run.box) == 5
    path, expansions = run.run_to_end()
    assert run.box_until == BOX_UNTIL  # no hand-over
    front = FlatSearch(*args, MODE_PO, box_until=0)
    assert front.box_until == 0
    other_path, other_expansions = front.run_to_end()
    assert other_expansions == expansions and np.array_equal(other_path, path)
    assert FlatSearch(*args, MODE_NORM).box_until == 0


def _coarse_grid(seed: int, rows: int = 14, cols: int = 14) -> tuple:
    """Kernel inputs of a grid with small integer criteria (exact ties everywhere), solar on."""
    rng = np.random.default_rng(seed)
    free = rng.random((rows, cols)) > 0.15
    free[0, 0] = free[-1, -1] = True
    n = rows * cols
    h = rng.integers(0, 4, n).astype(float)
    e = rng.integers(0, 3, n).astype(float)
    s_in = rng.integers(0, 3, (n, 8)).astype(float)
    return (*kernel_arrays(neighbour_table(free), np.ones(8), h, e, s_in), True, 0, n - 1)


@pytest.mark.parametrize("case", ["random", *range(6)])
def test_the_box_kernels_tiles_hold_the_open_cells_off_u(case: str | int) -> None:
    """With its tiles on (4x4 or 2x2 cells), at every expansion of a search: the tiles' members are
    exactly the open cells not listed in ``U``, each tile's box is its members' exact bounds, every
    cell of ``U`` sits in the list of an open witness that dominates it, and each criterion's
    minimum the pool keeps clean (found again from the tiles when lost) is the open cells' with its
    count. The coarse grids' ties put cells of ``U`` at a minimum (not counting them fails here)."""
    if case == "random":
        args = kernel_inputs(prepare(random_scenario(24, 24, 11, 0.15), corner_cutting=False))
        run = FlatSearch(*args, MODE_PO, box_until=10**9, box_tiles_from=4, tile_side=4)
    else:
        args = _coarse_grid(int(case))
        run = FlatSearch(*args, MODE_PO, box_until=10**9, box_tiles_from=2, tile_side=2)
    n = args[0].shape[0]
    listed_seen = 0
    minima_checked = 0
    while not run.advance(1)[0]:
        tof, tmem, tcnt, _, act, _, box, ti = run.tl[:8]
        if ti[2] == 0:
            continue
        upos = run.box[4]
        open_cells = set(np.flatnonzero(run.state == 1).tolist())
        members = [int(v) for p in range(ti[0]) for v in tmem[act[p], : tcnt[act[p]]]]
        assert sorted(members) == sorted(c for c in open_cells if upos[c] < 0)
        for p in range(ti[0]):
            cells = tmem[act[p], : tcnt[act[p]]]
            assert np.array_equal(box[:4, p], run.cn[cells].min(axis=0))
            assert np.array_equal(box[4:8, p], run.cn[cells].max(axis=0))
        crit = run.cn[sorted(open_cells)]
        for c in range(4):
            if run.dirty[c] == 0:  # CLEAN
                minima_checked += 1
                assert run.lohi[0, c] == crit[:, c].min()
                assert run.lohi[2, c] == np.count_nonzero(crit[:, c] == crit[:, c].min())
        for c in open_cells:
            w = int(upos[c])
            if w < 0:
                continue
            listed_seen += 1
            assert w in open_cells and upos[w] != c
            assert np.all(run.cn[w] <= run.cn[c]) and np.any(run.cn[w] < run.cn[c])
            y = run.nxt[n + w]  # c is in w's list
            while y != n + w and y != c:
                y = run.nxt[y]
            assert y == c
    assert minima_checked > 0 and run.tl[0].shape[0] == n and run.tl[7][0] > 1
    assert listed_seen > 0 or case != "random"
