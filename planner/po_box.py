"""``astar-po`` without the front: the open list as ``astar-norm``'s pool, and only the front's upper
ends (its box), from which the paper's choice follows exactly.

Why this is the paper's choice (:func:`planner.po_reference.select` over the front ``F`` of the open
list ``O``):

* every criterion's minimum over ``F`` is its minimum over ``O`` (the open cell with the smallest
  ``x_c``, ties by the other criteria in order, is dominated by none), so the normalisation needs
  only ``F``'s maxima ``H`` beyond what the pool already keeps;
* the normalised sum with ``F``'s ranges is non-decreasing in every criterion, also as computed in
  floating point (each term ``(x_c - lo_c) / span_c`` rounds monotonically), so a dominated cell
  never scores below its dominator: the smallest sum over ``O`` is the smallest over ``F``, and the
  cells of ``O`` that attain it include every dominator of those among them that are dominated.
  The choice is therefore the earliest entry among the cells that attain it and that no other such
  cell dominates (:func:`_box_argmin`).

Keeping ``H`` exact (per criterion a *holder*, a front cell at the maximum; a cell is *above* the
box when it exceeds ``H`` somewhere):

* a cell that enters above the box is checked against ``O`` (one vector pass): on the front it
  raises ``H`` where it exceeds it, else it is listed in ``U`` with a *witness*, an open cell that
  dominates it. A cell entering inside the box changes no maximum and is not checked;
* a holder that leaves ``O``, or that an entering cell dominates, makes its criterion *stale*
  (``H_c`` is then the front's maximum or above it): a front cell that reaches it holds it again
  (often the holder itself, back with a cheaper path, or a successor of the expanded holder of
  ``g``), else, before the next choice, ``H_c`` is found again by a descending scan (the open cells
  at the largest ``x_c`` below the last one tried, each checked until one is on the front; the
  dominated ones tried are listed in ``U``);
* when a witness leaves, the cells it witnessed are checked again: a new witness, or the cell is
  on the front now and raises ``H``.

``U`` holds every dominated cell above the box (the cells are above it only by entering so, or by
``H`` falling, and both list them), so no cell can join the front above the box unseen.

The tie rule compares each tied cell with every pool member at the same sum: ``O(t m)`` for ``t``
ties, which only coarse criteria reach (never on ``mars``: the fast path of one candidate within
the slack decides every selection there). (The argument holds under the scans' fast-math flags
too: they allow fused multiply-adds, which round monotonically, and no re-association.)

Cost per expansion, ``m`` open cells: the selection's vector passes over ``m`` (as ``astar-norm``'s
without its index), four branch-free dominance tests per entering cell against the holders
(whose criteria are kept beside ``H``: ``hc[c, c]`` is ``H_c``), a pass per check, and the list of
the cells a leaving cell witnessed (``U`` is one list per witness, :func:`planner.po_box_large._u_add`; it was one array
scanned whole at every leave, and with the descending scans passing over the cells already listed
this took ``astar-po`` on ``mars`` to 0.962 / 0.979 of its time at 70 / 250 deg, lockstep medians of
300 alternating pairs in a scratch script; on the goal map ``U`` holds 600-1,100 cells past 5 M
expansions). The pool keeps its minima only (``maxima=False`` in
:func:`planner.po_flat_pool._pool_add`): the maxima are ``H``, so no column is rescanned when its
last member at the pool's maximum leaves; and a cell that alone attains a criterion's minimum is
on the front without a pass (:func:`_dominator`). Measured on ``mars`` (counting copies of this
kernel): 0.35 checks per expansion at sun azimuth 70 and 0.20 at 250 (0.04 of them answered so),
0.06 and 0.03 descending scans, ``U`` under 10 cells; the minima-only pool, the column clean
again below its lost minimum (``LOW_LOST`` in :mod:`planner.po_flat_pool`), that shortcut and the
plain pass of :func:`_dominator` together took ``astar-po`` to 0.91 of its time at both angles
(lockstep against the kernel before, medians of 300 alternating pairs, a scratch script), and
``python -m benchmarks.bench_astar_po`` to 1.29-1.30 times ``astar-norm``'s time at 70 and
1.21-1.22 at 250 (it was 1.38-1.39 and 1.25-1.27);
``astar-po`` takes 0.71-0.72 and 0.70-0.84 of the front kernel's time (0.86 and 0.74 before those
changes; ``python -m benchmarks.bench_astar_po``, "front"), 0.40-0.90 on mars-like maps of
150-500 cells a side (``python -m benchmarks.bench_box``).
Large open lists: see :mod:`planner.po_box_large`, whose rules this kernel follows from
:data:`planner.po_flat.BOX_TILES_FROM` open cells on.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.astar import FOUND, NO_PATH, RUNNING
from planner.bits import bits_float, greatest_below
from planner.po_box_large import (
    _alone_at_a_minimum,
    _queue_clear,
    _raise,
    _refresh_tiles,
    _release,
    _rescan_tiles,
    _tile_dominator,
    _tile_fill,
    _u_add,
    _u_remove,
    tiles_pay,
)
from planner.po_flat_front import _dominated_member, _lex_sort, _link_after, _scan_up
from planner.po_flat_pool import (
    _INDEX_MASK,
    KEY_ROUNDING,
    NCRIT,
    SCORE_SLACK,
    _approx_scores,
    _count_at_most,
    _exact_score,
    _first_at,
    _min_key,
    _opened,
    _pool_add,
    _pool_remove,
    _prefetch_around,
    _queue_select,
    _refresh,
    _relaxed,
    _scan_fill,
)
from planner.po_flat_queue import QFROM, QSWIN, QVALID, nq_note, nq_off
from planner.po_flat_tiles import tile_add, tile_remove, tiles_live
from planner.po_reference import AT_GOAL, SKIP, successor


@njit(cache=True, inline="always")
def _dominates(b0: float, b1: float, b2: float, b3: float, a0: float, a1: float, a2: float, a3: float) -> bool:
    """Whether the vector ``b`` dominates ``a``: two branch-free sign tests."""
    le = np.int64(b0 <= a0) & np.int64(b1 <= a1) & np.int64(b2 <= a2) & np.int64(b3 <= a3)
    lt = np.int64(b0 < a0) | np.int64(b1 < a1) | np.int64(b2 < a2) | np.int64(b3 < a3)
    return (le & lt) != 0


@njit(cache=True, _nrt=False)  # called, not inlined: see "Compile time" in planner.po_flat
def _dominator(v: int, cn: np.ndarray, x: np.ndarray, pid: np.ndarray, count: int, lohi: np.ndarray,
               dirty: np.ndarray) -> int:
    """A pool cell that dominates pool cell ``v`` (-1 if none): none if ``v`` alone attains a
    criterion's minimum (the pool's counts say so without a pass), else the first in one vector
    pass. (Trying ``U``'s cells first, dominated themselves and so not chosen while they stay so,
    measured slower: lockstep on ``mars`` without that scan read 0.967 / 0.984 at 70 / 250 deg.)"""
    if _alone_at_a_minimum(v, cn, lohi, dirty):
        return -1
    w = _scan_up(x, count, cn[v, 0], cn[v, 1], cn[v, 2], cn[v, 3])
    return pid[w] if w >= 0 else -1


@njit(cache=True, inline="always")
def _check(v: int, cn: np.ndarray, x: np.ndarray, pid: np.ndarray, count: int, lohi: np.ndarray,
           dirty: np.ndarray, live: bool, tl: tuple) -> int:
    """A pool cell that dominates ``v`` (-1 if none), through the tiles once they are on, else one
    pass over the pool."""
    if live:
        return _tile_dominator(v, cn, lohi, dirty, tl)
    return _dominator(v, cn, x, pid, count, lohi, dirty)


@njit(cache=True, _nrt=False)
def _rescan(c: int, cn: np.ndarray, x: np.ndarray, pid: np.ndarray, count: int, lohi: np.ndarray,
            dirty: np.ndarray, hc: np.ndarray, hold: np.ndarray, nxt: np.ndarray, prv: np.ndarray, upos: np.ndarray,
            nu: int, n: int) -> int:
    """``H_c`` found again: the open cells in descending ``x_c``, each checked until one is on the
    front; the dominated ones tried are listed in ``U``, and those already listed are passed over
    unchecked (their witnesses are open: a leaving witness has its cells checked again). Returns
    ``U``'s size."""
    bound = np.inf
    while True:
        top = greatest_below(x, c, count, bound)
        if top == -np.inf:  # an empty pool
            hold[c] = -1
            return nu
        i = _first_at(x, c, 0, count, top)
        while i < count:
            v = pid[i]
            if upos[v] >= 0:  # listed in U: its witness, still open, dominates it
                i = _first_at(x, c, i + 1, count, top)
                continue
            w = _dominator(v, cn, x, pid, count, lohi, dirty)
            if w < 0:
                for k in range(NCRIT):
                    hc[c, k] = cn[v, k]
                hold[c] = v
                return nu
            nu = _u_add(v, w, nxt, prv, upos, nu, n)
            i = _first_at(x, c, i + 1, count, top)
        bound = top


@njit(cache=True, inline="always")
def _box_leave(v: int, cn: np.ndarray, x: np.ndarray, pid: np.ndarray, count: int, lohi: np.ndarray,
               dirty: np.ndarray, hc: np.ndarray, hold: np.ndarray, stale: np.ndarray, nxt: np.ndarray,
               prv: np.ndarray, upos: np.ndarray, nu: int, n: int, live: bool, tl: tuple, tmp: np.ndarray,
               qi: np.ndarray) -> int:
    """Cell ``v`` has left the pool: its criteria's maxima go stale if it held them, the cells it
    witnessed (its list) are checked again; those on the front now are noted to the queue of next
    choices (:func:`planner.po_flat_queue.nq_note`: a cell of ``U`` may score below its bound, its
    dominator no longer). Returns ``U``'s size."""
    if upos[v] >= 0:
        nu = _u_remove(v, nxt, prv, upos, nu)
    elif live:
        tile_remove(v, cn, tl)
    head = n + v
    if live:
        if nxt[head] != head:
            nu = _release(v, cn, lohi, dirty, hc, hold, stale, nxt, prv, upos, nu, n, tl, tmp, qi)
        y = head
    else:
        y = nxt[head]
        nxt[head] = head
        prv[head] = head
    while y != head:
        after = nxt[y]
        upos[y] = -1  # off v's list (emptied above)
        nu -= 1
        w = _dominator(y, cn, x, pid, count, lohi, dirty)
        if w >= 0:
            nu = _u_add(y, w, nxt, prv, upos, nu, n)
        else:  # on the front now
            _raise(y, cn, hc, hold, stale)
            nq_note(y, qi)
        y = after
    for c in range(NCRIT):
        if hold[c] == v:
            stale[c] = True
    return nu


@njit(cache=True, inline="always")
def _box_enter(v: int, cn: np.ndarray, x: np.ndarray, pid: np.ndarray, count: int, lohi: np.ndarray,
               dirty: np.ndarray, hc: np.ndarray, hold: np.ndarray, stale: np.ndarray, nxt: np.ndarray,
               prv: np.ndarray, upos: np.ndarray, nu: int, n: int, live: bool, tl: tuple) -> int:
    """Cell ``v`` has joined the pool: a holder it dominates leaves the front (its criterion goes
    stale); above the box, or at a stale maximum, it is checked and raises the box (or holds the
    maximum) or is listed. Returns ``U``'s size. (The holders it dominates as bits, ``stale`` written
    only when one is set, the box test without branches: that took ``astar-po`` on ``mars`` to
    0.948-0.956 of its time, lockstep of 300 pairs against ``stale |=`` at every entry and the
    test's ``or``, scratch; 1.16 cells enter per expansion there.)"""
    nxt[n + v] = n + v  # its list of witnessed cells, empty: it has just (re)entered
    prv[n + v] = n + v
    a0, a1, a2, a3 = cn[v, 0], cn[v, 1], cn[v, 2], cn[v, 3]
    dominated = np.int64(0)  # the holders' criteria are kept beside H: no lookup of the holder
    for c in range(NCRIT):
        dominated |= np.int64(_dominates(a0, a1, a2, a3, hc[c, 0], hc[c, 1], hc[c, 2], hc[c, 3])) << c
    if dominated != 0:  # (seldom: no store otherwise)
        for c in range(NCRIT):
            stale[c] |= (dominated >> c) & 1 != 0
    above = (a0 > hc[0, 0]) | (a1 > hc[1, 1]) | (a2 > hc[2, 2]) | (a3 > hc[3, 3])
    if not above:
        for c in range(NCRIT):
            above |= stale[c] and cn[v, c] == hc[c, c]
    if not above:
        if live:
            tile_add(v, cn, tl)
        return nu
    w = _check(v, cn, x, pid, count, lohi, dirty, live, tl)
    if w >= 0:
        return _u_add(v, w, nxt, prv, upos, nu, n)
    _raise(v, cn, hc, hold, stale)
    if live:
        tile_add(v, cn, tl)
    return nu


@njit(cache=True, _nrt=False)  # called (seldom: ties within the slack)
def _box_argmin(x: np.ndarray, pord: np.ndarray, count: int, fr: np.ndarray, buf: np.ndarray, limit: float,
                screened: bool) -> int:
    """Pool position of the choice among the members with ``buf[i] <= limit`` (all unless
    ``screened``): the smallest exact score; among the members at it, the earliest entry that no
    other member at it dominates (see the module docstring)."""
    best_score = np.inf
    for i in range(count):
        if not screened or buf[i] <= limit:
            s = _exact_score(x, i, fr)
            buf[i] = s
            best_score = min(best_score, s)
        else:
            buf[i] = np.inf
    best = -1
    for i in range(count):
        if buf[i] != best_score or (best >= 0 and pord[i] > pord[best]):
            continue
        dominated = False
        for k in range(count):
            if k != i and buf[k] == best_score and _dominated_member(x, i, x[0, k], x[1, k], x[2, k], x[3, k]):
                dominated = True
                break
        if not dominated:
            best = i
    return max(best, 0)


@njit(cache=True, inline="always")
def _inverse_gap(lo: float, hi: float) -> float:
    span = hi - lo
    return 1.0 / span if span > 0 else 0.0


@njit(cache=True, inline="always")
def _box_select(x: np.ndarray, xbits: np.ndarray, pid: np.ndarray, pord: np.ndarray, pos: np.ndarray, count: int,
                lohi: np.ndarray, dirty: np.ndarray, fr: np.ndarray, hc: np.ndarray, upos: np.ndarray,
                buf: np.ndarray, bufbits: np.ndarray, ix: tuple, cn: np.ndarray, live: bool, tl: tuple, nxt: np.ndarray,
                tmp: np.ndarray) -> int:
    """The cell ``astar-po`` expands: the pool's minima and the front's maxima normalise. From
    ``qi[QFROM]`` open cells on, the queue of next choices answers (:mod:`planner.po_flat_queue`,
    ranges ``fr``), filled when it runs dry from the tiles while that pays
    (:func:`planner.po_box_large.tiles_pay`), else by a vector pass as on the front kernel; a tie at
    its first score goes to :func:`_box_argmin`."""
    qf, qi = ix[7], ix[9]
    if count == 1:
        nq_off(qi)
        return pid[0]
    if live:
        if dirty[0] | dirty[1] | dirty[2] | dirty[3]:  # (a call passes the tiles' arrays: only when needed)
            _refresh_tiles(cn, lohi, dirty, nxt, tl, tmp)
    else:
        _refresh(xbits, count, lohi, dirty, ix)
    r0, r1 = _inverse_gap(lohi[0, 0], hc[0, 0]), _inverse_gap(lohi[0, 1], hc[1, 1])
    r2, r3 = _inverse_gap(lohi[0, 2], hc[2, 2]), _inverse_gap(lohi[0, 3], hc[3, 3])
    exact = not (r0 < np.inf and r1 < np.inf and r2 < np.inf and r3 < np.inf)  # a span below 2**-1024
    limit = np.inf
    if not exact and qf[QSWIN] > 0.0 and count >= qi[QFROM]:
        for c in range(NCRIT):
            fr[0, c] = lohi[0, c]
            fr[1, c] = hc[c, c]
        p = _queue_select(x, pid, pord, pos, count, fr, ix)
        if p < 0 and live and tiles_pay(count, tl):  # (the tiles hold the front: never empty)
            p = _tile_fill(pid, pord, pos, x, fr, r0, r1, r2, r3, ix[6][1], buf, qf, ix[8], qi, tl)
        elif p < 0:
            _approx_scores(x, count, fr, r0, r1, r2, r3, buf)
            p = _scan_fill(x, pid, pord, count, fr, buf, _min_key(bufbits, count), ix[6][1], qf, ix[8], qi)
        if _queue_clear(p, pid, upos, qf, qi):
            return pid[p]
        exact = True
    if qi[QVALID] != 0:
        nq_off(qi)
    if not exact:
        _approx_scores(x, count, lohi, r0, r1, r2, r3, buf)  # (reads the minima only)
        k1 = _min_key(bufbits, count)
        limit = bits_float(k1 & ~_INDEX_MASK) + KEY_ROUNDING + SCORE_SLACK
        if count <= _INDEX_MASK + 1 and _count_at_most(buf, count, limit) == 1:
            return pid[k1 & _INDEX_MASK]  # alone near the smallest: its dominators would be too
    for c in range(NCRIT):
        fr[0, c] = lohi[0, c]
        fr[1, c] = hc[c, c]
    return pid[_box_argmin(x, pord, count, fr, buf, limit, not exact)]


@njit(cache=True, _nrt=False)
def box_slice(
    succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray, s_in: np.ndarray,
    use_solar: bool, goal: int, width: int, g: np.ndarray, parent: np.ndarray, state: np.ndarray,
    order_of: np.ndarray, cn: np.ndarray, pos: np.ndarray, x: np.ndarray, pid: np.ndarray, pord: np.ndarray,
    lohi: np.ndarray, dirty: np.ndarray, fr: np.ndarray, hc: np.ndarray, hold: np.ndarray, stale: np.ndarray,
    nxt: np.ndarray, prv: np.ndarray, upos: np.ndarray, buf: np.ndarray, xbits: np.ndarray, bufbits: np.ndarray,
    ints: np.ndarray, ix: tuple, tl: tuple, tmp: np.ndarray, open_limit: int, budget: int,
) -> int:
    """At most ``budget`` expansions of Alg. 1 with the ``astar-po`` rule, and none once more than
    ``open_limit`` cells are open (then ``RUNNING``: the caller goes on with the front kernel,
    :func:`open_to_front`); returns a status. ``ints = [open count, entry counter, expansions,
    pool count, U's size]``; ``nxt``, ``prv``: ``U``'s lists, circular and doubly linked, one per
    witness with its sentinel at ``n + witness`` (the front kernel's lists, which it remakes at
    the hand-over); ``upos``: each cell's witness (-1 when not listed)."""
    n = succ.shape[0]
    m = ints[0]
    counter = ints[1]
    expansions = ints[2]
    count = ints[3]
    nu = ints[4]
    status = NO_PATH
    live = tiles_live(tl)
    while m > 0:
        if budget <= 0 or m > open_limit:
            status = RUNNING
            break
        if not live and count >= tl[7][1]:  # the open cells off U into the tiles
            if tl[0].shape[0] < n:  # (the caller makes them: :class:`planner.po_flat.FlatSearch`)
                status = RUNNING
                break
            for i in range(count):
                if upos[pid[i]] < 0:
                    tile_add(pid[i], cn, tl)
            tl[7][2] = 1
            live = True
        for c in range(NCRIT):
            if stale[c]:
                if live:
                    nu = _rescan_tiles(c, cn, hc, hold, nxt, prv, upos, nu, n, lohi, dirty, tl)
                else:
                    nu = _rescan(c, cn, x, pid, count, lohi, dirty, hc, hold, nxt, prv, upos, nu, n)
                stale[c] = False
        q = _box_select(x, xbits, pid, pord, pos, count, lohi, dirty, fr, hc, upos, buf, bufbits, ix, cn, live, tl, nxt,
                        tmp)
        _prefetch_around(q, width, succ, g, state)
        state[q] = 2
        m -= 1
        expansions += 1
        budget -= 1
        gq = g[q]
        found = False
        count = _pool_remove(q, x, pid, pord, pos, count, lohi, dirty, ix, False)
        nu = _box_leave(q, cn, x, pid, count, lohi, dirty, hc, hold, stale, nxt, prv, upos, nu, n, live, tl, tmp, ix[9])
        for d in range(8):  # the loop of flat_slice's astar-norm branch, with the box's two rules
            j, ng, sj = successor(q, d, succ, goal, gq, step, state, g, parent)
            if sj == SKIP:
                continue
            if sj == AT_GOAL:
                found = True
                break
            if sj == 1:
                count = _pool_remove(j, x, pid, pord, pos, count, lohi, dirty, ix, False)
                nu = _box_leave(j, cn, x, pid, count, lohi, dirty, hc, hold, stale, nxt, prv, upos, nu, n, live, tl,
                                tmp, ix[9])
            else:
                counter, m = _opened(j, counter, m, order_of, state)
            _relaxed(j, q, d, ng, g, parent, cn, h, e, s_in, use_solar)
            count = _pool_add(j, cn, order_of, x, pid, pord, pos, count, lohi, dirty, ix, False)
            nu = _box_enter(j, cn, x, pid, count, lohi, dirty, hc, hold, stale, nxt, prv, upos, nu, n, live, tl)
        if found:
            status = FOUND
            break
    ints[0] = m
    ints[1] = counter
    ints[2] = expansions
    ints[3] = count
    ints[4] = nu
    return status


@njit(cache=True)
def open_to_front(cn: np.ndarray, order_of: np.ndarray, x: np.ndarray, pid: np.ndarray, pord: np.ndarray,
                  pos: np.ndarray, count: int, lohi: np.ndarray, dirty: np.ndarray, nxt: np.ndarray,
                  prv: np.ndarray, n: int, ix: tuple) -> int:
    """The front kernel's state (:mod:`planner.po_flat_front`) from the box kernel's pool of the
    ``count`` open cells; returns the front's size.

    The open cells enter the emptied pool in lexicographic order of their criteria: a cell can be
    dominated only by cells before it in that order, so one pass over the front built so far tells
    whether it joins it or is listed under a dominator, and no cell that has joined ever leaves.
    The tiles are left empty: the front rule's next entry fills them if the front is large enough
    (:func:`planner.po_flat_tiles.tiles_follow`). Once per search: ``O(m F)`` for ``m`` open cells
    and a front of ``F``."""
    cells = pid[:count].copy()
    _lex_sort(cells, count, cn)
    dirty[:] = False
    lohi[:] = 0.0
    front = 0
    for k in range(count):
        v = cells[k]
        w = _scan_up(x, front, cn[v, 0], cn[v, 1], cn[v, 2], cn[v, 3])
        if w >= 0:
            _link_after(nxt, prv, n + pid[w], v)
            pos[v] = -1
        else:
            nxt[n + v] = n + v
            prv[n + v] = n + v
            front = _pool_add(v, cn, order_of, x, pid, pord, pos, front, lohi, dirty, ix)
    return front
