"""The flat kernel of ``astar-norm``/``astar-po`` (dense criterion columns, vector scans, approximate
scores re-checked exactly) against recomputing the front and the normalisation from scratch."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from helpers import random_open_list_steps, random_scenario
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.astar_po import (
    MODE_MATLAB,
    MODE_NORM,
    MODE_PO,
    flat_kernel,
    kernel_inputs,
    paper_kernel,
    pareto_front,
    reference_kernel,
    search_norm,
    select,
)
from planner.errors import InputError
from planner.grid import neighbour_table
from planner.plan import plan, prepare
from planner.po_flat_front import (
    _PAD,
    _dominated_member,
    _dominates_member,
    _front_enter,
    _front_leave,
    _probe,
    _scan,
    _scan_up,
)
from planner.po_flat_index import new_index
from planner.po_flat_pool import CLEAN, LOW_LOST, NCRIT, _pool_add, _pool_remove, _select
from planner.po_flat_tiles import new_tiles
from planner.po_reference import kernel_arrays


class FlatOpenList:
    """An open list held by the flat kernel's structures, filled and emptied by hand."""

    def __init__(self, n: int, mode: int, width: int = 7, tiles_from: int = 0, **index: int) -> None:
        self.n, self.mode = n, mode
        self.ix = new_index(n, **index)
        self.tl = new_tiles(n, width, tiles_from)
        self.state = np.zeros(n, np.int8)
        self.order_of = np.zeros(n, np.int64)
        self.cn = np.zeros((n, NCRIT))
        self.pos = np.full(n, -1, np.int64)
        self.nxt = np.full(2 * n, -1, np.int64)
        self.prv = np.full(2 * n, -1, np.int64)
        self.x = np.zeros((NCRIT, n))
        self.pid = np.zeros(n, np.int64)
        self.pord = np.zeros(n, np.int64)
        self.lohi = np.zeros((4, NCRIT))
        self.dirty = np.zeros(NCRIT, np.int8)
        self.buf = np.zeros(n)
        self.tmp = np.zeros(n, np.int64)
        self.count = 0

    def _pool(self) -> tuple:
        return self.x, self.pid, self.pord, self.pos

    def enter(self, cell: int, crit: np.ndarray, order: int) -> None:
        if self.state[cell] == 1:
            self.leave(cell)
        self.cn[cell] = 0.0
        self.cn[cell, : len(crit)] = crit
        self.order_of[cell] = order
        self.state[cell] = 1
        if self.mode == MODE_NORM:
            self.count = _pool_add(cell, self.cn, self.order_of, *self._pool(), self.count, self.lohi, self.dirty,
                                   self.ix)
        else:
            self.count = _front_enter(cell, self.cn, self.order_of, *self._pool(), self.count, self.lohi,
                                      self.dirty, self.nxt, self.prv, self.n, self.tmp, self.ix, self.tl)

    def leave(self, cell: int) -> None:
        if self.mode == MODE_NORM:
            self.count = _pool_remove(cell, *self._pool(), self.count, self.lohi, self.dirty, self.ix)
        else:
            self.count = _front_leave(cell, self.cn, self.order_of, *self._pool(), self.count, self.lohi,
                                      self.dirty, self.nxt, self.prv, self.n, self.tmp, self.ix, self.tl)
        self.state[cell] = 0

    def select(self) -> int:
        return int(_select(self.x, self.x.view(np.int64), self.pid, self.pord, self.pos, self.count, self.lohi,
                           self.dirty, self.buf, self.buf.view(np.int64), self.mode, self.ix))

    def pool(self) -> set[int]:
        return set(self.pid[: self.count].tolist())


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 80), st.integers(3, 4), st.integers(0, 10**6),
       st.sampled_from([MODE_NORM, MODE_PO, MODE_MATLAB]), st.integers(1, 40), st.sampled_from([0, 5, 10**9]))
def test_flat_selection_equals_scratch(m: int, k: int, seed: int, mode: int, width: int, tiles_from: int) -> None:
    """Random open lists built by entries, re-entries (a cell's criteria change, as when its g
    improves) and removals; after every step the flat choice is the one recomputed from scratch,
    the pool is the open list (astar-norm) or exactly its Pareto front, and the ranges are exact.
    The front's queries go through tiles of grids of any width, from any front size, or never."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 90))
    ol = FlatOpenList(n, mode, width, tiles_from)
    scale = 10.0 ** rng.integers(-3, 4, size=k)  # criteria of very different magnitudes
    for cells in random_open_list_steps(ol, rng, n, k, m, scale):
        if not len(cells):
            assert ol.count == 0
            continue
        crit = ol.cn[cells, :k]
        front = set(cells[pareto_front(crit)].tolist())
        assert ol.pool() == (set(cells.tolist()) if mode == MODE_NORM else front)
        members = ol.cn[sorted(ol.pool())]
        lo, hi = members.min(axis=0), members.max(axis=0)
        exact = np.stack([lo, hi, (members == lo).sum(axis=0), (members == hi).sum(axis=0)])
        if mode != MODE_MATLAB:  # before the choice: a column whose min was lost keeps its max exactly
            low_lost = ol.dirty == LOW_LOST
            assert np.array_equal(ol.lohi[1::2, low_lost], exact[1::2, low_lost])
            assert (members[:, low_lost] > ol.lohi[0, low_lost]).all()
        assert ol.select() == cells[select(crit, ol.order_of[cells], mode)]
        if mode != MODE_MATLAB:  # ranges not marked for recomputation are the pool's exact min and max
            kept = ol.dirty == CLEAN
            assert np.array_equal(ol.lohi[:, kept], exact[:, kept])
            assert ol.count == 1 or kept.all()  # a selection among several refreshes them


def test_probe_is_dominance() -> None:
    """The sign test of the differences is the project's dominance, ties and equal vectors included."""
    rng = np.random.default_rng(3)
    x = np.round(rng.random((NCRIT, 200)) * 3) / 3
    for a in np.round(rng.random((60, NCRIT)) * 3) / 3:
        w, d, top = _probe(x, 200, *a, True)
        dom = [bool((x[:, i] <= a).all() and (x[:, i] < a).any()) for i in range(200)]
        sub = [bool((a <= x[:, i]).all() and (a < x[:, i]).any()) for i in range(200)]
        assert w == (min(i for i in range(200) if dom[i]) if any(dom) else -1)
        assert d == sum(sub) and top == (max(i for i in range(200) if sub[i]) if any(sub) else -1)
        for i in range(200):
            assert _dominates_member(x, i, *a) == dom[i] and _dominated_member(x, i, *a) == sub[i]


@pytest.mark.parametrize("width", [1, 7, 8, 9, 30, 64])
def test_padded_scan_is_the_probe(width: int) -> None:
    """The pass over the pool rounded up to _PAD (free slots set to the probed vector) answers as
    the plain pass, for every pool size up to the columns' width (no room: the plain pass), and
    leaves the members alone."""
    rng = np.random.default_rng(width)
    for count in range(width + 1):
        x = np.round(rng.random((NCRIT, width)) * 3) / 3
        members = x[:, :count].copy()
        for a in np.round(rng.random((20, NCRIT)) * 3) / 3:
            assert _scan(x, count, *a, True) == _probe(x, count, *a, True)
            assert _scan(x, count, *a, False)[0] == _probe(x, count, *a, False)[0]
            if count + _PAD <= width:
                assert (x[:, count : count + _PAD] == a[:, None]).all()
            for b in (a, x[:, rng.integers(count)] if count else a, -a * 1e300, a * 1e301):
                assert _scan_up(x, count, *b) == _probe(x, count, *b, False)[0]  # equal members, huge a0
        assert np.array_equal(x[:, :count], members)


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("corner", [False, True])
def test_flat_searches_equal_the_scratch_kernel(seed: int, corner: bool) -> None:
    """Same expansions and same path as recomputing front and normalisation at every expansion,
    and as the tree kernel, on solar (4 criteria) random grids of several shapes."""
    rows, cols = 12 + 3 * seed, 31 - 2 * seed
    problem = prepare(random_scenario(rows, cols, 300 + seed, 0.15 + 0.03 * seed), corner_cutting=corner)
    args = kernel_inputs(problem)
    assert args[5]  # the solar criterion
    for mode in (MODE_NORM, MODE_PO, MODE_MATLAB):
        ref = reference_kernel(*args, mode, False)
        flat = flat_kernel(*args, mode)
        tree = paper_kernel(*args, mode, problem.width)
        assert flat[1] == ref[1] == tree[1] and np.array_equal(flat[0], ref[0]) and np.array_equal(tree[0], ref[0])


def test_kernels_agree_through_the_planner_and_unknown_kernel_is_refused() -> None:
    problem = prepare(random_scenario(20, 24, 7, 0.2))
    flat, tree = search_norm(problem), search_norm(problem, kernel="tree")
    assert flat.expansions == tree.expansions and np.array_equal(flat.paths[0], tree.paths[0])
    assert plan(problem, "astar-norm").expansions == flat.expansions
    with pytest.raises(InputError, match="unknown kernel 'fast'"):
        search_norm(problem, kernel="fast")


def test_spans_too_small_to_invert_fall_back_to_exact_scores() -> None:
    """A subnormal span (1 / span overflows) must not reach the approximate pass: the choice is the
    reference's, on hand-made pools and on whole searches (found by review: a wrong cell, then a
    crash, before the fallback)."""
    for rows in ([[0.0, 1.0, 0.0, 0.0], [1e-310, 0.0, 0.0, 0.0], [0.0, 0.5, 1e-310, 0.0]],
                 [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 1e-311, 0.0], [1.0, 0.0, 1e-311, 0.0]]):
        crit = np.array(rows)
        ol = FlatOpenList(len(crit), MODE_NORM)
        for cell, c in enumerate(crit):
            ol.enter(cell, c, cell)
        assert ol.select() == select(crit, np.arange(len(crit)), MODE_NORM)
    rng = np.random.default_rng(3)
    for _ in range(40):
        rows, cols = (int(v) for v in rng.integers(4, 12, 2))
        succ = neighbour_table(np.ones((rows, cols), bool))
        n = rows * cols
        h = rng.integers(0, 3, n).astype(float)
        e = rng.integers(0, 2, n) * 1e-310
        args = (*kernel_arrays(succ, np.ones(8), h, e, np.zeros((n, 8))), False, 0, n - 1)
        for mode in (MODE_NORM, MODE_PO):
            ref, flat = reference_kernel(*args, mode, False), flat_kernel(*args, mode)
            assert flat[1] == ref[1] and np.array_equal(flat[0], ref[0])


def test_a_search_compiles_only_the_kernel_it_runs() -> None:
    """A fresh process's ``astar-norm`` and ``astar-po`` load or compile the flat kernel and never
    the tree kernel (whose cold compile would add tens of seconds to a first search); ``astar-po``
    on a map too small to hand over to the front kernel has loaded the hand-over and the front
    kernel all the same (its warm-up does), so a long search does not compile them midway."""
    code = ("from planner.plan import plan, prepare; from planner.scenarios import load_scenario; "
            "from planner import astar_po, po_box, po_flat; p = prepare(load_scenario('paper-sim:0')); "
            "assert p.scenario.costmap.obstacle.size <= po_flat.BOX_UNTIL; plan(p, 'astar-po'); "  # no hand-over
            "print(len(po_flat.flat_slice.signatures), len(po_box.open_to_front.signatures), "
            "len(astar_po._paper_slice.signatures)); plan(p, 'astar-norm'); "
            "print(len(astar_po._paper_slice.signatures))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert int(out[0]) >= 1 and int(out[1]) == 1 and int(out[2]) == int(out[3]) == 0, out
