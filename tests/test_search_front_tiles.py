"""The spatial tiles over ``astar-po``'s front (:mod:`planner.po_flat_tiles`): they hold exactly the
front with exact boxes, their queries answer as a pass over the front, and whole searches that
query them make the scratch kernel's choices."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import random_open_list_steps, random_scenario
from hypothesis import given, settings
from hypothesis import strategies as st
from test_search_flat import FlatOpenList

from planner.astar_po import MODE_MATLAB, MODE_PO, FlatSearch, kernel_inputs, reference_kernel
from planner.grid import neighbour_table
from planner.plan import prepare
from planner.po_flat_front import _lex_sort
from planner.po_flat_pool import NCRIT
from planner.po_flat_tiles import TILE, grid_width, new_tiles, tile_add, tile_dominator, tile_query, tile_remove


def _check_tiles(tl: tuple, cn: np.ndarray, front: set[int]) -> None:
    """Every front cell sits in its tile at its slot, the active tiles are those with members, and
    each active box is the exact lower and upper corner of its members' criteria."""
    tof, tmem, tcnt, tslot, act, apos, box, ti = tl[:8]
    held = {int(tmem[t, i]) for t in range(len(tcnt)) for i in range(tcnt[t])}
    assert held == front and int(tcnt.sum()) == len(front)
    for v in front:
        assert tmem[tof[v], tslot[v]] == v
    active = act[: ti[0]]
    assert sorted(active.tolist()) == sorted(np.flatnonzero(tcnt > 0).tolist())
    for p, t in enumerate(active):
        assert apos[t] == p
        members = cn[tmem[t, : tcnt[t]]]
        assert np.array_equal(box[:NCRIT, p], members.min(axis=0))
        assert np.array_equal(box[NCRIT:2 * NCRIT, p], members.max(axis=0))
    assert (apos[tcnt == 0] == -1).all()


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 120), st.integers(3, 4), st.integers(0, 10**6), st.sampled_from([MODE_PO, MODE_MATLAB]),
       st.integers(1, 40))
def test_tiles_hold_the_front_with_exact_boxes(m: int, k: int, seed: int, mode: int, width: int) -> None:
    """After every entry, re-entry and removal of a random open list (ties and duplicates in half of
    the runs), the tiles hold exactly the front and their boxes are exact."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 120))
    ol = FlatOpenList(n, mode, width, 0)
    for _ in random_open_list_steps(ol, rng, n, k, m):
        _check_tiles(ol.tl, ol.cn, ol.pool())


def _dominates(a: np.ndarray, b: np.ndarray) -> bool:
    return bool((a <= b).all() and (a < b).any())


@pytest.mark.parametrize("seed", range(4))
def test_queries_answer_as_a_pass_over_the_members(seed: int) -> None:
    """For members scattered over a grid (coarse values: ties, equal vectors), the tiles name a
    dominator exactly when one exists, and otherwise exactly the members the vector dominates."""
    rng = np.random.default_rng(seed)
    rows, cols = 40, int(rng.integers(1, 70))
    n = rows * cols
    cn = np.round(rng.random((n, NCRIT)) * 5) / 5
    tl = new_tiles(n, cols)
    members = rng.choice(n, size=min(n, 300), replace=False)
    for v in members:
        tile_add(int(v), cn, tl)
    for v in members[: len(members) // 3]:  # some leave again: boxes shrink, tiles empty
        tile_remove(int(v), cn, tl)
    kept = members[len(members) // 3 :]
    out = np.empty(n, np.int64)
    for a in np.vstack([np.round(rng.random((80, NCRIT)) * 5) / 5, cn[kept[:40]]]):
        dominators = {int(u) for u in kept if _dominates(cn[u], a)}
        dominated = {int(u) for u in kept if _dominates(a, cn[u])}
        w, d = tile_query(*a, cn, tl, out)
        assert (w in dominators) if dominators else (w == -1 and set(out[:d].tolist()) == dominated)
        assert d == (0 if dominators else len(dominated))
        wd = tile_dominator(*a, cn, tl)
        assert (wd in dominators) if dominators else wd == -1


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("corner", [False, True])
def test_searches_through_the_tiles_equal_the_scratch_kernel(seed: int, corner: bool) -> None:
    """With the tiles queried from the first front cell on (and never), the front rules make the
    scratch kernel's expansions and path, on solar random grids of several shapes (the front kernel
    from the start: ``box_until=0``)."""
    rows, cols = 14 + 4 * seed, 37 - 3 * seed
    problem = prepare(random_scenario(rows, cols, 900 + seed, 0.1 + 0.04 * seed), corner_cutting=corner)
    args = kernel_inputs(problem)
    for mode in (MODE_PO, MODE_MATLAB):
        ref = reference_kernel(*args, mode, False)
        for tiles_from in (0, 10**9):
            flat = FlatSearch(*args, mode, tiles_from=tiles_from, box_until=0).run_to_end()
            assert flat[1] == ref[1] and np.array_equal(flat[0], ref[0])


def test_a_large_front_goes_through_the_tiles_and_keeps_the_choices() -> None:
    """A 60x60 grid whose front outgrows the planner's threshold: same expansions and path with the
    default threshold as with the tiles never used."""
    problem = prepare(random_scenario(60, 60, 5, 0.2), corner_cutting=True)
    args = kernel_inputs(problem)
    tiled, plain = FlatSearch(*args, MODE_PO, box_until=0), FlatSearch(*args, MODE_PO, tiles_from=10**9, box_until=0)
    widest = 0
    while not tiled.advance(50)[0]:
        widest = max(widest, int(tiled.ints[3]))
    a, b = tiled.path(), plain.run_to_end()
    assert tiled.expansions == b[1] and np.array_equal(a, b[0])
    assert widest >= int(tiled.tl[7][1])  # the tiles answered some of the queries


@settings(max_examples=120, deadline=None)
@given(st.integers(0, 200), st.integers(1, 4), st.integers(0, 10**6), st.integers(-1, 40))
def test_lex_sort_orders_lists_of_any_length(nc: int, levels: int, seed: int, swaps: int) -> None:
    """Insertion sort for short lists; for long ones insertion sort while it is cheap (nearly sorted
    lists: sorted, then ``swaps`` random pairs swapped), else merge sort with room for a second
    copy past the list, heapsort without (random order: ``swaps`` -1): the order of the criteria
    rows is lexicographic every way (equal rows adjacent)."""
    rng = np.random.default_rng(seed)
    cn = rng.integers(0, levels + 1, (max(nc, 1), NCRIT)).astype(float)
    order = rng.permutation(nc).astype(np.int64)
    if swaps >= 0 and nc > 1:
        order = np.array(sorted(order.tolist(), key=lambda i: tuple(cn[i])), np.int64)
        for _ in range(swaps):
            i, j = rng.integers(0, nc, 2)
            order[i], order[j] = order[j], order[i]
    a = np.full(2 * nc if seed % 2 else nc, -1, np.int64)  # with room for the merge sort's copy, or without
    a[:nc] = order
    _lex_sort(a, nc, cn)
    a = a[:nc]
    assert sorted(a.tolist()) == list(range(nc))
    rows = [tuple(cn[i]) for i in a]
    assert rows == sorted(rows)


@pytest.mark.parametrize(("rows", "cols"), [(1, 9), (5, 1), (7, 13), (30, 17)])
def test_grid_width_from_the_successor_table(rows: int, cols: int) -> None:
    """The width is read off a downward move; a grid with none (one row, or every cell below
    blocked) is one strip of all its cells, a valid partition."""
    free = np.ones((rows, cols), bool)
    assert grid_width(neighbour_table(free)) == (cols if rows > 1 else rows * cols)
    if rows > 1:
        free[1:] = False
        assert grid_width(neighbour_table(free)) == rows * cols
    tof = new_tiles(rows * cols, cols)[0].reshape(rows, cols)
    assert tof.max() + 1 == -(-rows // TILE) * -(-cols // TILE)
    assert (tof == (np.arange(rows)[:, None] // TILE) * -(-cols // TILE) + np.arange(cols) // TILE).all()
