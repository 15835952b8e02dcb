"""The flat kernel of ``astar-norm`` / ``astar-po`` / ``astar-po-matlab``: the selection pool (the
open list, or its Pareto front) held as dense criterion columns and scanned with vector instructions,
and, once the pool is large, a score index over it (:mod:`planner.po_flat_index`).

The searches' open lists are short on small maps (about 100 cells on ``mars``) and grow to
thousands on large ones (650 in the first 100 000 expansions of the 1000x1000 goal map of
``benchmarks/bench_scale.py``, 2,500-11,500 later; the front holds 60-80 % of them). Their
normalised sums are nearly level (bounding boxes of members sorted by entry, cell, ``g`` or
``g + h`` rule out 0-14 % of them, ``benchmarks/pool_bounds.py``), but with the ranges of all criteria
but one nearly fixed, buckets of that criterion with heaps of the weighted rest rule out all but a
few dozen (:mod:`planner.po_flat_index`), so small pools are scanned and large ones searched.
Every choice is the one of recomputing the front and the normalisation from
scratch (:func:`planner.po_reference.select`):

* **Pool** (:func:`_pool_add`, :func:`_pool_remove`): the members' criteria ``(g, h, e, s)`` in four
  contiguous columns (``s = 0`` without the solar criterion: a zero-range criterion contributes
  nothing to a score and never decides a dominance), their cells and entry orders beside them;
  removal moves the last member into the hole. The range ``[lo, hi]`` of each column, and how
  many members attain each end, are updated on entry and removal; the column is rescanned (one
  vector pass) only when the last member at an end leaves.
* **Selection** (:func:`_select`): from 1,024 members on (``astar-norm`` only: the front's members
  churn too much, :data:`FRONT_INDEX_FROM`), the score index's branch and bound hands
  over the few members that can be within ``1e-8`` of the smallest sum, scored afresh as below.
  Otherwise one vector pass computes every member's normalised sum with
  multiplications by ``1 / span`` instead of divisions (exact to about ``1e-14``; a span too small
  to invert, below 2^-1024, falls back to exact scores for every member), a second the
  smallest key (the score's bits, whose order is the order of non-negative doubles, with the
  member's position in the low bits), a third counts the members within ``1e-8`` of it. When that
  is one, the key names the exact argmin; otherwise those members are scored exactly as
  the reference does (``sum((x - lo) / span)`` in criterion order, zero-range criteria skipped)
  and the smallest exact score wins, ties to the earliest entry. From 512 members on
  (:data:`planner.po_flat_queue.SCAN_FROM`; ``astar-po``'s front, which has no index) the pass also
  scores exactly the members within ``3e-3`` of the smallest and keeps them as the queue of next
  choices (:mod:`planner.po_flat_queue`), which answers the following selections while it holds
  one, as it does the index's. ``astar-po-matlab`` takes the smallest ``g``.
* **Box** (``astar-po``; while at most :data:`BOX_UNTIL` cells are open, which the planner never
  passes): the pool is the open list,
  as for ``astar-norm``, and only the front's maxima are kept (:mod:`planner.po_box`: the front's
  minima are the open list's, and with the front's ranges no dominated cell scores below its
  dominator, so the open list's least sum is the front's); then the front below is built once
  from the open list (:func:`planner.po_box.open_to_front`) and kept from there on.
* **Front** (the front rules; :func:`_front_enter`, :func:`_front_leave`): an open cell off the
  front sits in the list of a front cell that dominated it when checked (circular doubly linked
  lists with one sentinel per cell). An entering cell is checked against the front, in one vector
  pass over a front under 256 cells and through spatial tiles of the front with bounding boxes
  (:mod:`planner.po_flat_tiles`) from 256 on; if nothing dominates it, the front cells it
  dominates leave with their lists into its list. When a front cell leaves (the selected cell
  after its successors entered, so that its cells find them there), only the cells of its
  list are re-checked, in lexicographic order of their criteria (a cell never dominates one before
  it), against the front; none of them can dominate a front cell (it would be dominated by the
  leaving cell, so would that front cell).

Cost per expansion (``m`` open cells, ``F`` front cells): the selection ``O(m)`` vector work (about
0.5 ns per member on this machine) below 1,024 members, above it the index's logarithmic updates and
the tree and heap nodes its branch and bound visits; the front
rules ``O(F)`` per entering successor below 256 front cells, above it one vector pass over the
``F / 7`` or so active tiles' boxes and the members of the few tiles (1-3 of about 200 on the goal
map) whose box can hold an answer. The slice runs without numba's reference counting (see
:func:`flat_slice`).
Compile time: numba's ``inline="always"`` copies a helper's code into every call site, and the
kernel's compile time grew faster than its code (numba's pipeline timings,
``flat_slice.overloads[sig].metadata["pipeline_times"]``, put most of it in numba's own passes
over the inlined code, not in LLVM). So each of the rules is reached from one call site (the
slice's loop leaves the pool or the front at one and enters it at one; the dominated members are
listed before they are absorbed), and the helpers that run seldom or do much per call (the
index's build, a bucket's growth, a column's or bucket's range rescan, the branch and bound, the
queue's fill, the sort of a long list) are called, compiled without reference counting too.
The first ``astar-norm`` search on a cold cache then took 81.1 s instead
of 221.8 s (``python -m benchmarks.bench_first_plan --cold``; part of it is that the tree kernel
is no longer warmed up with it), with the same search states and ``benchmarks/ab_kernel.py``
within its run-to-run spread of the inlined version.
Memory: about 150 bytes per grid cell (56 of them the index's), 12 more for ``astar-po``'s tiles,
allocated lazily (``np.empty``), and 8 for the box kernel's witness of each cell in its list ``U``
(set at the start: the lists themselves live in the front's arrays until the hand-over).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.astar import FOUND, NO_PATH, RUNNING
from planner.po_box import box_slice, open_to_front
from planner.po_flat_front import _front_enter, _front_leave
from planner.po_flat_index import new_index
from planner.po_flat_pool import NCRIT, _opened, _pool_add, _pool_remove, _prefetch_around, _relaxed, _select
from planner.po_flat_queue import BOX_QCAP
from planner.po_flat_tiles import FILL_RETRY, TILE, TILES_FROM, grid_width, new_tiles
from planner.po_reference import AT_GOAL, MODE_NORM, MODE_PO, SKIP, SlicedSearch, kernel_arrays, successor


@njit(cache=True, _nrt=False)  # no reference counting: see the docstring
def flat_slice(
    succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray, s_in: np.ndarray,
    use_solar: bool, goal: int, mode: int, width: int, g: np.ndarray, parent: np.ndarray, state: np.ndarray,
    order_of: np.ndarray, cn: np.ndarray, pos: np.ndarray, nxt: np.ndarray, prv: np.ndarray,
    x: np.ndarray, pid: np.ndarray, pord: np.ndarray, lohi: np.ndarray, dirty: np.ndarray,
    buf: np.ndarray, tmp: np.ndarray, xbits: np.ndarray, bufbits: np.ndarray, ints: np.ndarray,
    ix: tuple, tl: tuple, budget: int,
) -> int:
    """At most ``budget`` expansions of Alg. 1 (see :mod:`planner.astar_po`); returns a status.

    ``ints = [open count, entry counter, expansions, pool count]``; the pool is the open list
    (``astar-norm``) or its front; ``xbits``, ``bufbits`` are int64 views of ``x``, ``buf``.
    ``width``: the grid's width, or 0: with a width, the selected cell's successor row and the
    costs and states of the rows around it are prefetched (``llvm.prefetch``) while the pool lets
    the cell go; on large maps they are cache misses, which the pool's work then hides.
    Compiled without numba's reference counting (``_nrt=False``; it allocates nothing): with it,
    every inlined helper that takes arrays costs a few atomic increments and decrements, and the
    kernel takes 1.3-2.3x as long (``benchmarks/bench_astar_po.py``, "counted").
    """
    n = succ.shape[0]
    keep_front = mode != MODE_NORM
    m = ints[0]
    counter = ints[1]
    expansions = ints[2]
    count = ints[3]
    status = NO_PATH
    while m > 0:
        if budget <= 0:
            status = RUNNING
            break
        q = _select(x, xbits, pid, pord, pos, count, lohi, dirty, buf, bufbits, mode, ix)
        _prefetch_around(q, width, succ, g, state)
        state[q] = 2
        m -= 1
        expansions += 1
        budget -= 1
        gq = g[q]
        found = False
        if keep_front:  # the front's rules: each inlined once (one call site for leaving, one for
            j = q  # entering), which halves the kernel's compile time; the successors are relaxed,
            sj = 1  # then at d = 8 the selected cell leaves, so that the cells it releases find the
            ng = gq  # successors on the front (sj and ng are set here for numba's typing only)
            for d in range(9):
                if d < 8:
                    j, ng, sj = successor(q, d, succ, goal, gq, step, state, g, parent)
                    if sj == SKIP:
                        continue
                    if sj == AT_GOAL:
                        found = True
                        break
                    if sj != 1:  # new, or closed and reopened (line 15)
                        counter, m = _opened(j, counter, m, order_of, state)
                else:
                    j = q
                    sj = 1
                if sj == 1:
                    count = _front_leave(j, cn, order_of, x, pid, pord, pos, count, lohi, dirty, nxt, prv, n,
                                         tmp, ix, tl)
                if d < 8:
                    _relaxed(j, q, d, ng, g, parent, cn, h, e, s_in, use_solar)
                    count = _front_enter(j, cn, order_of, x, pid, pord, pos, count, lohi, dirty, nxt, prv, n,
                                         tmp, ix, tl)
        else:  # the open list's rules are small: this plain loop is faster (the loop above, for both
            # rules, took 1.066-1.069x as long per expansion in two runs of ab_kernel)
            count = _pool_remove(q, x, pid, pord, pos, count, lohi, dirty, ix)
            for d in range(8):
                j, ng, sj = successor(q, d, succ, goal, gq, step, state, g, parent)
                if sj == SKIP:
                    continue
                if sj == AT_GOAL:
                    found = True
                    break
                if sj == 1:
                    count = _pool_remove(j, x, pid, pord, pos, count, lohi, dirty, ix)
                else:  # line 15
                    counter, m = _opened(j, counter, m, order_of, state)
                _relaxed(j, q, d, ng, g, parent, cn, h, e, s_in, use_solar)
                count = _pool_add(j, cn, order_of, x, pid, pord, pos, count, lohi, dirty, ix)
        if found:
            status = FOUND
            break
    ints[0] = m
    ints[1] = counter
    ints[2] = expansions
    ints[3] = count
    return status


#: Pool size from which ``astar-po``'s selection (over the front) would use the score index: never.
#: The front's members churn (they leave whenever a cell entering dominates them, and come back
#: when their dominator leaves), and the index's upkeep then costs more than the scans it saves:
#: 1.9x the time per expansion over expansions 10-15 M of the goal map (0.78x over 1-6 M, while
#: the front is smaller), and the long searches spend most of their time late
#: (``python -m benchmarks.bench_front_tiles``, "score index on the front").
FRONT_INDEX_FROM = 10**12

#: ``astar-po`` runs on the box kernel (:mod:`planner.po_box`) while at most this many cells are
#: open, then on the front kernel, built once from the open list (:func:`planner.po_box.open_to_front`):
#: the planner never hands over. With the box kernel's checks through tiles and its selection
#: through the queue of next choices on large open lists (:mod:`planner.po_box_large`), the whole
#: search on the 1000x1000 goal map of ``benchmarks/bench_scale.py`` took 1,576 ns per expansion
#: against 2,184 with a hand-over at 2,048 (``benchmarks/ab_kernel.py``, lockstep, same search
#: states), though the front kernel is ahead late in that search (1.098 over expansions 120-122 M);
#: the 500x500 mars-like map took 0.28 of the front kernel's time (``bench_box``). With one pass
#: over the open list per check and per selection it had handed over at 2,048 open cells
#: (``bench_box --until``: 3,072 took 1.54 of the front kernel's time over the first 5 M
#: expansions). Tests hand over early to keep the front
#: kernel's hand-over exact.
BOX_UNTIL = 1 << 62

#: The box kernel checks cells through tiles of the open cells off its list ``U``
#: (:mod:`planner.po_flat_tiles`) from this many open cells on, instead of a pass over the open list.
BOX_TILES_FROM = 512


class FlatSearch(SlicedSearch):
    """State of one run of Alg. 1 on the flat kernel, advanced in bounded slices.

    Parameters
    ----------
    succ, step, h, e, s_in, use_solar, start, goal, mode
        As for :func:`planner.po_reference.reference_kernel`.
    tiles_from
        Front size from which the tiles (:mod:`planner.po_flat_tiles`) hold the front and answer the
        front rules' queries instead of a pass over it; the default is the planner's, tests vary it.
    prefetch
        Prefetch the selected cell's neighbourhood (see :func:`flat_slice`; no effect on results,
        ``benchmarks/bench_score_index.py`` times it off).
    box_until
        ``astar-po`` only: the box kernel (:mod:`planner.po_box`) while at most this many cells are
        open, then the front kernel (0: the front kernel from the start); the same choices either
        way, the default is the planner's, tests vary it.
    box_tiles_from
        The box kernel: open cells from which its checks and descending scans go through tiles of
        the open cells off its list ``U`` (:mod:`planner.po_box_large`); tests vary it.
    tile_side
        Side of both kernels' tiles in cells (:data:`planner.po_flat_tiles.TILE`; no effect on
        results: tests use small tiles, so that their small grids span many).
    fill_retry
        The box kernel: fills of its queue by a pass over the open list between two tries of the
        tiles while these do not pay (:data:`planner.po_flat_tiles.FILL_RETRY`; 0: always the
        tiles; no effect on results, tests vary it).
    **index
        Options of the score index and its queue of next choices
        (:func:`planner.po_flat_index.new_index`: ``min_count``, ``drift``, ``per_bucket``,
        ``window``, ``queue_from``, ``scan_window``, ``queue_cap``: 64 for the box kernel); the
        defaults are the planner's (for the front rules no index unless ``min_count`` is given,
        :data:`FRONT_INDEX_FROM`), tests vary them.
    """

    def __init__(self, succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray,
                 s_in: np.ndarray, use_solar: bool, start: int, goal: int, mode: int, tiles_from: int = TILES_FROM,
                 prefetch: bool = True, box_until: int = BOX_UNTIL, box_tiles_from: int = BOX_TILES_FROM,
                 tile_side: int = TILE, fill_retry: int = FILL_RETRY, **index: int) -> None:
        n = succ.shape[0]
        width = grid_width(succ)
        self.static = (*kernel_arrays(succ, step, h, e, s_in), bool(use_solar), int(goal), int(mode),
                       width if prefetch else 0)
        self.start, self.goal = int(start), int(goal)
        self.g = np.empty(n)
        self.parent = np.empty(n, np.int64)
        self.state = np.zeros(n, np.int8)  # 0 new, 1 open, 2 closed
        self.order_of = np.empty(n, np.int64)
        self.cn = np.empty((n, NCRIT))
        self.pos = np.empty(n, np.int64)  # pool position of an open cell, -1 when off the front
        keep_front = mode != MODE_NORM
        links = 2 * n if keep_front else 1  # cells, then one sentinel per cell
        self.nxt = np.empty(links, np.int64)
        self.prv = np.empty(links, np.int64)
        self.x = np.empty((NCRIT, n))
        self.pid = np.empty(n, np.int64)
        self.pord = np.empty(n, np.int64)
        self.lohi = np.zeros((4, NCRIT))  # min, max, members at the min, at the max
        self.dirty = np.zeros(NCRIT, np.int8)  # CLEAN, LOW_LOST or RANGE_LOST (po_flat_pool)
        self.buf = np.empty(n)
        self.tmp = np.empty(n if keep_front else 1, np.int64)
        self.bits = (self.x.view(np.int64), self.buf.view(np.int64))
        self.ints = np.zeros(5, np.int64)  # the last: the box kernel's U size
        if keep_front:
            index.setdefault("min_count", FRONT_INDEX_FROM)
        self.box_until = int(box_until) if mode == MODE_PO and box_until > 0 else 0
        if self.box_until:  # a queue over the open list (the front kernel's, after a hand-over, keeps it)
            index.setdefault("queue_cap", BOX_QCAP)
        self.ix = new_index(n, **index)
        # the front's tiles: made at the box kernel's hand-over (most small searches never reach it)
        self._tiles = (n, width, tiles_from, tile_side) if keep_front else (1, 1, tiles_from)
        self._box_tiles = (n, width, max(int(box_tiles_from), 1), tile_side, int(fill_retry))
        self.tl = new_tiles(1, 1, self._box_tiles[2]) if self.box_until else new_tiles(*self._tiles)
        if self.box_until:  # the box kernel's state; its U's lists live in nxt and prv until the front kernel's
            self.box = (np.zeros((2, NCRIT)), np.zeros((NCRIT, NCRIT)), np.full(NCRIT, start, np.int64),
                        np.zeros(NCRIT, np.bool_), np.full(n, -1, np.int64))
        self.status = RUNNING
        if self.start == self.goal:
            self.status = FOUND
            return
        self.g[start] = 0.0
        self.state[start] = 1
        self.order_of[start] = 0
        self.cn[start] = (0.0, h[start], e[start], 0.0)
        if keep_front:
            self.nxt[n + start] = self.prv[n + start] = n + start
        self.ints[3] = _pool_add(self.start, self.cn, self.order_of, self.x, self.pid, self.pord, self.pos, 0,
                                 self.lohi, self.dirty, self.ix)
        self.ints[0] = 1
        if self.box_until:
            self.box[1][:] = self.cn[start]  # each criterion's holder: the start

    def slice_args(self) -> tuple:
        """The arguments of :func:`flat_slice` before ``budget``: the map's inputs, then the state."""
        return (*self.static, self.g, self.parent, self.state, self.order_of, self.cn, self.pos, self.nxt,
                self.prv, self.x, self.pid, self.pord, self.lohi, self.dirty, self.buf, self.tmp, *self.bits,
                self.ints, self.ix, self.tl)

    def _slice(self, budget: int) -> int:
        if self.box_until:
            done = int(self.ints[2])
            fr, hc, hold, stale, upos = self.box
            while True:
                status = box_slice(*self.static[:7], self.static[8], self.g, self.parent, self.state,
                                   self.order_of, self.cn, self.pos, self.x, self.pid, self.pord, self.lohi,
                                   self.dirty, fr, hc, hold, stale, self.nxt, self.prv, upos, self.buf, *self.bits,
                                   self.ints, self.ix, self.tl, self.tmp, self.box_until,
                                   budget - (int(self.ints[2]) - done))
                if status == RUNNING and self.tl[0].shape[0] == 1 < self.g.shape[0] and \
                        self.ints[3] >= self.tl[7][1] and self.ints[0] <= self.box_until:
                    self.tl = new_tiles(*self._box_tiles)  # the box kernel's tiles (it stopped for them)
                    continue
                break
            if status != RUNNING or self.ints[0] <= self.box_until:
                return status
            self.ints[3] = open_to_front(self.cn, self.order_of, self.x, self.pid, self.pord, self.pos,
                                         int(self.ints[3]), self.lohi, self.dirty, self.nxt, self.prv,
                                         self.g.shape[0], self.ix)
            self.box_until = 0
            self.box = ()
            self.tl = new_tiles(*self._tiles)
            budget -= int(self.ints[2]) - done
            if budget <= 0:
                return RUNNING
        return flat_slice(*self.slice_args(), budget)


def flat_kernel(succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray, s_in: np.ndarray,
                use_solar: bool, start: int, goal: int, mode: int, **options: int) -> tuple[np.ndarray, int]:
    """Alg. 1 with the chosen selection rule on the flat kernel, run to the end; returns
    ``(flat path, expansions)``, the same as :func:`planner.po_reference.reference_kernel`
    (``options``: :class:`FlatSearch`'s, such as ``box_until`` or the score index's)."""
    return FlatSearch(succ, step, h, e, s_in, use_solar, start, goal, mode, **options).run_to_end()
