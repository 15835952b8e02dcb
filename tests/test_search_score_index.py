"""The score index of the flat kernel's pool (:mod:`planner.po_flat_index`: buckets of one
criterion, heaps of the weighted rest, a tree of bucket bounds): same choices as recomputing the
front and the normalisation from scratch, and a consistent structure after every step."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import random_open_list_steps, random_scenario
from hypothesis import given, settings
from hypothesis import strategies as st
from test_search_flat import FlatOpenList

from planner.astar_po import MODE_NORM, MODE_PO, kernel_inputs, pareto_front, reference_kernel, select
from planner.plan import prepare
from planner.po_flat import FlatSearch
from planner.po_flat_index import BUILDS, CRIT, LEAVES, LO, NBUCKETS, VALID, R

#: Options that build the index on any pool of two or more (the planner's wait for 1,024 members),
#: rebuilt at any move of the ranges or used with keys far off (a large error bound to carry).
EAGER = ({"min_count": 2, "drift": 0.0, "per_bucket": 1}, {"min_count": 3, "drift": 1e-3, "per_bucket": 2},
         {"min_count": 2, "drift": 0.7, "per_bucket": 5}, {"min_count": 2, "drift": 3.0, "per_bucket": 1})


def check_index(ol: FlatOpenList) -> None:
    """A valid index holds exactly the pool, each bucket a heap on its keys, the keys the weighted
    sums of the other criteria, and every tree node the minima of its children."""
    hf, hn, bk, bf, ixi, ixf, _ = ol.ix
    if not ixi[VALID]:
        return
    b, nb, leaves = int(ixi[CRIT]), int(ixi[NBUCKETS]), int(ixi[LEAVES])
    cells = []
    for k in range(nb):
        st_, cnt = int(bk[0, k]), int(bk[1, k])
        assert 0 <= cnt <= bk[2, k]
        keys = hf[st_:st_ + cnt, 0]
        assert all(keys[(i - 1) // 2] <= keys[i] for i in range(1, cnt))
        assert bf[leaves + k, 1] == (keys[0] if cnt else np.inf)
        assert cnt == 0 or bf[leaves + k, 0] <= hf[st_:st_ + cnt, 1].min()
        for s in range(st_, st_ + cnt):
            p = int(hn[0, s])
            v = int(ol.pid[p])
            cells.append(v)
            assert hn[1, p] == s and hn[2, p] == k and hf[s, 1] == ol.cn[v, b]
            want = sum((ol.cn[v, c] - ixf[LO + c]) * ixf[R + c] for c in range(4) if c != b)
            assert hf[s, 0] == pytest.approx(want, abs=1e-12)
    assert sorted(cells) == sorted(ol.pool())
    for i in range(1, leaves):
        assert bf[i, 0] == min(bf[2 * i, 0], bf[2 * i + 1, 0]) and bf[i, 1] == min(bf[2 * i, 1], bf[2 * i + 1, 1])


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 120), st.integers(3, 4), st.integers(0, 10**6), st.sampled_from([MODE_NORM, MODE_PO]),
       st.sampled_from(range(len(EAGER))))
def test_indexed_selection_equals_scratch(m: int, k: int, seed: int, mode: int, opt: int) -> None:
    """Random open lists (entries, re-entries with new criteria, removals; ties and duplicates in
    half the runs, magnitudes 1e-3 to 1e3): the indexed choice is the one recomputed from scratch
    after every step, and the index stays consistent."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 90))
    ol = FlatOpenList(n, mode, **EAGER[opt])
    scale = 10.0 ** rng.integers(-3, 4, size=k)
    for cells in random_open_list_steps(ol, rng, n, k, m, scale):
        if not len(cells):
            continue
        crit = ol.cn[cells, :k]
        assert ol.select() == cells[select(crit, ol.order_of[cells], mode)]
        check_index(ol)
        if mode == MODE_PO:
            assert ol.pool() == set(cells[pareto_front(crit)].tolist())


def test_the_index_serves_long_stable_pools() -> None:
    """Ranges that stay put (criteria drawn once, within fixed bounds) with one criterion moving:
    the index is built, stays valid through entries and removals, and chooses as from scratch."""
    rng = np.random.default_rng(5)
    n = 600
    ol = FlatOpenList(n, MODE_NORM, min_count=50, per_bucket=3)
    for cell in (0, 1):  # fixed ends for g, h and s
        ol.enter(cell, np.array([0.0, 1.0, 0.5, 0.0]) if cell == 0 else np.array([1.0, 0.0, 0.5, 1.0]), cell)
    order = 2
    used = 0
    for step in range(1500):
        live = np.flatnonzero(ol.state == 1)
        if len(live) > 60 and rng.random() < 0.45:
            cell = int(rng.choice(live[live > 1]))
            ol.leave(cell)
        else:
            cell = int(rng.integers(2, n))
            ol.enter(cell, np.array([rng.random(), rng.random(), rng.random() * (1 + step / 500), rng.random()]),
                     order if ol.state[cell] != 1 else int(ol.order_of[cell]))
            order += 1
        cells = np.flatnonzero(ol.state == 1)
        assert ol.select() == cells[select(ol.cn[cells], ol.order_of[cells], MODE_NORM)]
        check_index(ol)
        used += int(ol.ix[4][VALID])
    assert ol.ix[4][CRIT] == 2 and ol.ix[4][BUILDS] >= 1
    assert used > 1000  # the index chose most of the time


@pytest.mark.parametrize("seed", range(6))
def test_indexed_searches_equal_the_scratch_kernel(seed: int) -> None:
    """Whole searches with the index built from the smallest pools: same expansions and path as the
    from-scratch reference, on solar (4 criteria) random grids."""
    rows, cols = 14 + 3 * seed, 30 - 2 * seed
    problem = prepare(random_scenario(rows, cols, 900 + seed, 0.12 + 0.03 * seed), corner_cutting=bool(seed % 2))
    args = kernel_inputs(problem)
    for mode in (MODE_NORM, MODE_PO):
        ref = reference_kernel(*args, mode, False)
        for opts in EAGER:
            run = FlatSearch(*args, mode, **opts)
            path, expansions = run.run_to_end()
            assert expansions == ref[1] and np.array_equal(path, ref[0])


def test_index_on_a_large_search_changes_nothing_and_is_used() -> None:
    """A 150x150 map where the open list (and its front) grows past 64 members: the index is built,
    and both searches are the ones without it (which the tests above tie to the scratch kernel),
    expansion for expansion."""
    problem = prepare(random_scenario(150, 150, 41, 0.2, sun=None), corner_cutting=False)
    args = kernel_inputs(problem)
    assert not args[5]  # three criteria, as on the goal map
    for mode in (MODE_NORM, MODE_PO):
        fast = FlatSearch(*args, mode, min_count=64)
        plain = FlatSearch(*args, mode, min_count=10**9)
        a, b = fast.run_to_end(), plain.run_to_end()
        assert fast.ix[4][BUILDS] > 0 and plain.ix[4][BUILDS] == 0
        assert a[1] == b[1] and np.array_equal(a[0], b[0])
