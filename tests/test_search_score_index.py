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
from planner.po_flat_index import BUILDS, CRIT, LEAVES, LO, NBUCKETS, VALID, R, ix_build
from planner.po_flat_index_query import ix_candidates
from planner.po_flat_pool import PRUNE_SLACK, SCORE_SLACK, _exact_score
from planner.po_flat_queue import QCAP, QEND, QFILLS, QHITS, QMOVED, QSC, new_queue, nq_rescore

#: Options that build the index on any pool of two or more (the planner's wait for 1,024 members),
#: rebuilt at any move of the ranges or used with keys far off (a large error bound to carry), with
#: the queue of next choices off, narrow, the planner's, or so wide that it fills up
#: (:mod:`planner.po_flat_queue`).
EAGER = ({"min_count": 2, "drift": 0.0, "per_bucket": 1, "window": 0.0},
         {"min_count": 3, "drift": 1e-3, "per_bucket": 2, "window": 1e-3},
         {"min_count": 2, "drift": 0.7, "per_bucket": 5},
         {"min_count": 2, "drift": 3.0, "per_bucket": 1, "window": 10.0})
#: Options with no index and the queue filled by the vector pass from the smallest pools: the
#: planner's window, one wide enough to fill (and to be narrowed past ``FILL_CAP`` members), one in between.
SCANNED = ({"min_count": 10**9, "queue_from": 2},
           {"min_count": 10**9, "queue_from": 2, "scan_window": 10.0},
           {"min_count": 10**9, "queue_from": 3, "scan_window": 1e-3},
           {"min_count": 2, "drift": 1e-3, "per_bucket": 2, "queue_from": 2, "scan_window": 0.05})


def check_index(ol: FlatOpenList) -> None:
    """A valid index holds exactly the pool, each bucket a heap on its keys, the keys the normalised
    sums with the ranges of the build, each leaf the range of its bucket's criterion and its root
    key, and every tree node the minima (and the largest criterion) of its children."""
    hf, hn, bk, bf, ixi, ixf, _, _, _, _ = ol.ix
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
        assert cnt == 0 or bf[leaves + k, 0] <= hf[st_:st_ + cnt, 1].min() - ixf[LO + b]  # less the build's minimum
        assert cnt == 0 or bf[leaves + k, 2] >= hf[st_:st_ + cnt, 1].max() - ixf[LO + b]
        for s in range(st_, st_ + cnt):
            p = int(hn[0, s])
            v = int(ol.pid[p])
            cells.append(v)
            assert hn[1, p] == s and hn[2, p] == k and hf[s, 1] == ol.cn[v, b]
            want = sum((ol.cn[v, c] - ixf[LO + c]) * ixf[R + c] for c in range(4))
            assert hf[s, 0] == pytest.approx(want, abs=1e-12)
    assert sorted(cells) == sorted(ol.pool())
    for i in range(1, leaves):
        assert bf[i, 0] == min(bf[2 * i, 0], bf[2 * i + 1, 0]) and bf[i, 1] == min(bf[2 * i, 1], bf[2 * i + 1, 1])
        assert bf[i, 2] == max(bf[2 * i, 2], bf[2 * i + 1, 2])


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 120), st.integers(3, 4), st.integers(0, 10**6), st.sampled_from([MODE_NORM, MODE_PO]),
       st.sampled_from(EAGER + SCANNED))
def test_indexed_selection_equals_scratch(m: int, k: int, seed: int, mode: int, opt: dict) -> None:
    """Random open lists (entries, re-entries with new criteria, removals; ties and duplicates in
    half the runs, magnitudes 1e-3 to 1e3): the indexed choice, and the scanned one with the queue
    of next choices, is the one recomputed from scratch after every step, and the index stays
    consistent."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 90))
    ol = FlatOpenList(n, mode, **opt)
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
        for opts in EAGER + SCANNED:
            run = FlatSearch(*args, mode, **opts, box_until=0)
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
        fast = FlatSearch(*args, mode, min_count=64, box_until=0)
        plain = FlatSearch(*args, mode, min_count=10**9, box_until=0)
        a, b = fast.run_to_end(), plain.run_to_end()
        assert fast.ix[4][BUILDS] > 0 and plain.ix[4][BUILDS] == 0
        assert a[1] == b[1] and np.array_equal(a[0], b[0])
        if mode == MODE_NORM:  # the queue answered some of the index's selections
            qi = fast.ix[9]
            assert qi[QHITS] > 1000 and qi[QFILLS] > 0.1 * a[1], (int(qi[QHITS]), int(qi[QFILLS]), a[1])
            off = FlatSearch(*args, mode, min_count=64, window=0.0, box_until=0)
            assert off.run_to_end()[1] == a[1] and off.ix[9][QHITS] == off.ix[9][QFILLS] == 0


def test_the_scans_queue_serves_the_front_and_changes_nothing() -> None:
    """``astar-po`` on a 150x150 map whose front grows past 64 cells, with no index (the planner's
    for the front): with the vector pass filling the queue of next choices from 64 members, the
    queue answers a share of the selections past that size (219 k of ``astar-po``'s 715 k
    expansions here, 227 k of ``astar-norm``'s 727 k), and the
    search is the one without it (which the
    tests above tie to the scratch kernel), expansion for expansion; the same for ``astar-norm``."""
    problem = prepare(random_scenario(150, 150, 41, 0.2, sun=None), corner_cutting=False)
    args = kernel_inputs(problem)
    for mode in (MODE_PO, MODE_NORM):
        queued = FlatSearch(*args, mode, min_count=10**9, queue_from=64, box_until=0)
        plain = FlatSearch(*args, mode, min_count=10**9, window=0.0, box_until=0)
        a, b = queued.run_to_end(), plain.run_to_end()
        assert a[1] == b[1] and np.array_equal(a[0], b[0])
        qi = queued.ix[9]
        assert qi[QHITS] > 0.2 * a[1] and qi[QFILLS] > 100, (int(qi[QHITS]), int(qi[QFILLS]), a[1])
        assert plain.ix[9][QHITS] == plain.ix[9][QFILLS] == 0


def test_queue_rescoring_is_the_exact_score() -> None:
    """The queue's vector rescoring gives the reference's exact score bit for bit (it must: the
    queue's order is the selection's), spans of zero included."""
    rng = np.random.default_rng(4)
    for _ in range(200):
        qf, qx, qi = new_queue()
        k = int(rng.integers(1, QCAP + 1))
        qx[:, :k] = rng.random((4, k)) * 10.0 ** rng.integers(-3, 4, size=(4, 1))
        lohi = np.zeros((4, 4))
        lohi[0] = qx[:, :k].min(axis=1) - rng.random(4) * (rng.random(4) < 0.5)
        lohi[1] = np.where(rng.random(4) < 0.2, lohi[0], qx[:, :k].max(axis=1) + rng.random(4))
        qi[QEND] = k
        nq_rescore(lohi, qf, qx, qi)
        assert all(qf[QSC + e] == _exact_score(qx, e, lohi) for e in range(k))


def test_the_queue_answers_and_follows_moving_ranges() -> None:
    """Members entering and leaving between fixed ends of every criterion (two members that never
    leave), then ends that move (members beyond them enter, and leave): the queue of next choices
    answers most selections, each the one from scratch, a selection repeated without a change
    answers the same, and the queue follows the moves (its entries scored again, its threshold
    lowered by the bound) instead of ending."""
    rng = np.random.default_rng(11)
    n = 300
    ol = FlatOpenList(n, MODE_NORM, min_count=8, per_bucket=2, window=0.05)
    ol.enter(0, np.array([0.0, 1.0, 0.0, 1.0]), 0)
    ol.enter(1, np.array([1.0, 0.0, 1.0, 0.0]), 1)
    order = 2
    qi = ol.ix[9]
    for phase in range(2):
        for _ in range(2000):
            live = np.flatnonzero(ol.state == 1)
            if len(live) > 40 and rng.random() < 0.5:
                ol.leave(int(ol.select()) if rng.random() < 0.7 else int(rng.choice(live[live > 1])))
            else:
                cell = int(rng.integers(2, n))
                crit = np.round(rng.random(4) * 16) / 16 * 0.48 + 0.01  # inside the ends, scoring below them; ties
                if phase and rng.random() < 0.1:  # beyond an end, by a little
                    crit[rng.integers(4)] = 1.0 + rng.random() * 0.01 if rng.random() < 0.5 else -rng.random() * 0.01
                ol.enter(cell, crit, order if ol.state[cell] != 1 else int(ol.order_of[cell]))
                order += 1
            cells = np.flatnonzero(ol.state == 1)
            want = cells[select(ol.cn[cells], ol.order_of[cells], MODE_NORM)]
            assert ol.select() == want and ol.select() == want
        if phase == 0:
            assert qi[QHITS] > 2000 and qi[QMOVED] == 0
            hits = int(qi[QHITS])
    assert qi[QMOVED] > 100 and qi[QHITS] > hits + 1000, (int(qi[QMOVED]), int(qi[QHITS]), hits)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("far", [3.0, -2.0])
def test_bounds_hold_when_the_bucketed_range_moves(seed: int, far: float) -> None:
    """Sums level to within a quarter over criterion 2 (bucketed) and ``g``, the index built by
    hand, then the bucketed criterion's range widened (a member far beyond it enters: ``x_b``'s
    weight shrinks, so a node's bound must take its largest ``x_b``) or narrowed (its lowest
    members leave: the weight grows, the smallest ``x_b``): the choice is the one from scratch,
    and the branch and bound keeps every member within the slack of the smallest sum."""
    rng = np.random.default_rng(seed)
    n = 400  # slots to spare: the index has room to grow a bucket
    ol = FlatOpenList(n, MODE_NORM, min_count=10**9, drift=10.0, per_bucket=2)
    ol.enter(0, np.array([0.0, 1.0, 1.0, 0.5]), 0)  # the ends of g; they never score low (h)
    ol.enter(1, np.array([2.0, 1.0, 0.5, 0.5]), 1)
    xb = np.sort(rng.random(150))
    for i, v in enumerate(xb):  # g / 2 + x_b level to within a quarter: many buckets near the smallest
        ol.enter(i + 2, np.array([1.0 - v + 0.5 * rng.random(), 0.5, v, 0.5]), i + 2)
    r = [1.0 / (ol.lohi[1, c] - ol.lohi[0, c]) for c in range(3)]
    ix_build(ol.x, ol.count, ol.lohi, r[0], r[1], r[2], 0.0, 2, ol.ix)
    if far < 0:
        for cell in range(2, 2 + len(xb) // 3):
            ol.leave(cell)
    else:
        ol.enter(n - 1, np.array([1.9, 0.5, far, 0.5]), n - 1)
    cells = np.flatnonzero(ol.state == 1)
    crit = ol.cn[cells]
    assert ol.select() == cells[select(crit, ol.order_of[cells], MODE_NORM)]  # (refreshes the ranges)
    lo_b, hi_b = ol.lohi[0, 2], ol.lohi[1, 2]
    r_b = 1.0 / (hi_b - lo_b)
    assert ol.ix[4][VALID] and ol.ix[4][CRIT] == 2 and (r_b < 0.5 * r[2] if far > 0 else r_b > 1.2 * r[2])
    span = crit.max(axis=0) - crit.min(axis=0)
    sums = ((crit - crit.min(axis=0)) / np.where(span > 0, span, 1.0)).sum(axis=1)
    near = set(cells[sums <= sums.min() + SCORE_SLACK].tolist())
    ncand, _ = ix_candidates(lo_b, hi_b, r_b, PRUNE_SLACK, ol.ix, ol.buf)
    found = {int(ol.pid[ol.ix[1][0, s]]) for s in ol.ix[6][1, :ncand]}
    assert near <= found and len(found) < len(cells) // 4  # all the near ones, and few others
