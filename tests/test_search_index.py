"""The indexed selection of ``astar-norm``/``astar-po`` (spatial tree, incremental front with
witnesses, branch and bound) against recomputing the front and the normalisation from scratch."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import random_open_list_steps, random_scenario
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.astar_po import (
    MODE_MATLAB,
    MODE_NORM,
    MODE_PO,
    _enter,
    _leave,
    _select_indexed,
    build_tree,
    kernel_inputs,
    paper_kernel,
    pareto_front,
    reference_kernel,
    select,
)
from planner.plan import prepare


class OpenList:
    """An open list held by the indexed kernel's structures, filled and emptied by hand."""

    def __init__(self, rows: int, cols: int, k: int, mode: int, leaf_cells: int) -> None:
        n = rows * cols
        self.width, self.k, self.mode = cols, k, mode
        self.rect, self.links, self.leaf_of = build_tree(rows, cols, leaf_cells)
        nodes = self.rect.shape[0]
        self.state = np.zeros(n, np.int8)
        self.infront = np.zeros(n, np.int8)
        self.order_of = np.zeros(n, np.int64)
        self.cn = np.zeros((n, k + 1))  # column k: g + h
        self.wl = np.full((n, 4), -1, np.int32)
        self.omin, self.omax = np.full((nodes, k + 1), np.inf), np.full((nodes, k + 1), -np.inf)
        self.fmin, self.fmax = np.full((nodes, k + 1), np.inf), np.full((nodes, k + 1), -np.inf)
        self.seeds = np.arange(min(n, 3), dtype=np.int64)  # any cells: scored first if open
        self.stack_n, self.stack_b, self.out = np.empty(256, np.int64), np.empty(256), np.empty(n, np.int64)

    def _common(self) -> tuple:
        return (self.mode != MODE_NORM, self.cn, self.state, self.infront, self.wl, self.omin, self.omax,
                self.fmin, self.fmax, self.rect, self.links, self.leaf_of, self.width, self.k, self.stack_n,
                self.stack_b)

    def enter(self, cell: int, crit: np.ndarray, order: int) -> None:
        if self.state[cell] == 1:
            _leave(cell, *self._common(), self.out)
        self.cn[cell, : self.k] = crit
        self.cn[cell, self.k] = crit[0] + crit[1]
        self.order_of[cell] = order
        _enter(cell, *self._common(), self.out)

    def leave(self, cell: int) -> None:
        _leave(cell, *self._common(), self.out)

    def select(self) -> int:
        mem, lo, hi = ((self.state, self.omin, self.omax) if self.mode == MODE_NORM
                       else (self.infront, self.fmin, self.fmax))
        return _select_indexed(self.cn, mem, self.order_of, lo, hi, self.rect, self.links, self.width,
                               self.k, self.mode, self.stack_n, self.stack_b, self.seeds, len(self.seeds))


def test_tree_covers_every_cell_once() -> None:
    for rows, cols in ((1, 1), (1, 37), (18, 20), (33, 7), (64, 64)):
        rect, links, leaf_of = build_tree(rows, cols, 16)
        leaves = np.flatnonzero(links[:, 0] < 0)
        area = (rect[leaves, 1] - rect[leaves, 0]) * (rect[leaves, 3] - rect[leaves, 2])
        assert area.sum() == rows * cols and area.max() <= 16
        cells = np.arange(rows * cols)
        r, c = cells // cols, cells % cols
        lr = rect[leaf_of]
        assert ((lr[:, 0] <= r) & (r < lr[:, 1]) & (lr[:, 2] <= c) & (c < lr[:, 3])).all()
        assert (links[1:, 2] < np.arange(1, len(links))).all()  # parents before children


@settings(max_examples=150, deadline=None)
@given(st.integers(1, 60), st.integers(3, 4), st.integers(0, 10**6), st.sampled_from([1, 4, 16]),
       st.sampled_from([MODE_NORM, MODE_PO, MODE_MATLAB]))
def test_indexed_selection_equals_scratch(m: int, k: int, seed: int, leaf_cells: int, mode: int) -> None:
    """Random open lists built by a random sequence of entries, re-entries (a cell's criteria
    change, as when its g improves) and removals; after every step the indexed choice is the one
    recomputed from scratch, and so are the front and the ranges."""
    rng = np.random.default_rng(seed)
    rows, cols = int(rng.integers(1, 12)), int(rng.integers(1, 12))
    ol = OpenList(rows, cols, k, mode, leaf_cells)
    for cells in random_open_list_steps(ol, rng, rows * cols, k, m):
        if not len(cells):
            assert ol.select() == -1
            continue
        crit = ol.cn[cells, :k]
        front = set(cells[pareto_front(crit)].tolist())
        if mode != MODE_NORM:
            assert set(np.flatnonzero(ol.infront == 1).tolist()) == front
        assert ol.select() == cells[select(crit, ol.order_of[cells], mode)]


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("corner", [False, True])
def test_whole_searches_equal_the_scratch_kernel(seed: int, corner: bool) -> None:
    """Same expansions and same path as recomputing front and normalisation at every expansion,
    on solar (4 criteria) random grids of several shapes."""
    rows, cols = 14 + 3 * seed, 30 - 2 * seed
    problem = prepare(random_scenario(rows, cols, 100 + seed, 0.2 + 0.03 * seed), corner_cutting=corner)
    args = kernel_inputs(problem)
    assert args[5]  # the solar criterion
    for mode in (MODE_NORM, MODE_PO, MODE_MATLAB):
        ref = reference_kernel(*args, mode, False)
        new = paper_kernel(*args, mode, problem.width)
        assert new[1] == ref[1] and np.array_equal(new[0], ref[0])
