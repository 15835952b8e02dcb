"""The box kernel's rules on large open lists (:mod:`planner.po_box`): ``U`` as one list per witness,
tiles of the open cells off ``U`` for the checks and the descending scans, the release of a
leaving witness's cells in lexicographic order, and the check of the queue of next choices' answer.

Large open lists (the 1000x1000 goal map of ``benchmarks/bench_scale.py``: 1,300-6,600 open
cells over its first 16 M expansions, ``U`` 60-1,100 of them). Counted there with the kernel's
passes (a scratch counting copy): cells entering above the box checked 0.002-0.14 times per
expansion, witnessed cells re-checked 0.03-0.68, and the descending scans, which pass over the
cells already in ``U``, 0.005-0.27 (without passing over them 0.05-25: a scan tried up to 440
cells, most of them listed). So the checks are few, but each pass over the open list grew with it,
as did the selection's. From :data:`planner.po_flat.BOX_TILES_FROM` open cells on:

* the checks go through tiles (:mod:`planner.po_flat_tiles`) of the open cells *off* ``U``, which
  answer every check (a dominator in ``U`` is dominated by its witness, and so on to a cell off
  ``U``); a leaving witness's cells are checked in lexicographic order of their criteria, so that
  those of them that could dominate a later one are placed first (:func:`_release`);
* a descending scan takes the cell at the tiles' largest upper corner in ``x_c``, checks it, and
  moves it to ``U`` if dominated (:func:`_rescan_tiles`);

and from ``qi[QFROM]`` (512) open cells on the selection goes through the queue of next choices
as on the front kernel (:mod:`planner.po_flat_queue`, with the ranges ``(lo, H)``): its bound
holds for every cell inside the box, a cell of ``U`` that joins the front is noted to it, and a
tie at its first score, or a first cell in ``U``, goes to :func:`planner.po_box._box_argmin` (:func:`_queue_clear`).
Measured against the front kernel on the same search states (``python -m benchmarks.ab_kernel --a .
--b . --b-options '{"box_until": 1000000000}' --rule astar-po``, with a queue of 16 entries): 0.878
of its time per expansion over expansions 20-22 M of the goal map, 0.728 over 60-62 M and 1.098 over
120-122 M (the open list, 7,700 cells there, then costs more than the front kernel's front; 64
entries, :data:`planner.po_flat_queue.BOX_QCAP`, read 0.906 of 16's at 20-22 M and 1.002 at 100-102
M); ``python -m benchmarks.bench_box --until 0 2048 4096 1000000000 --sizes 250 500``: the goal
map's first 5 M expansions 0.73 of its time (1.96 with the passes, which is why the planner used to
hand over to the front kernel at 2,048 open cells, :func:`planner.po_box.open_to_front`), the 500x500 mars-like map
0.35 (0.71-0.78; 0.28 once the planner stopped handing over). So the planner no longer hands over
(:data:`planner.po_flat.BOX_UNTIL`). At 20 M expansions of the goal map the kernel's time goes to
the queue's fills (27 %, a pass over the open list), the rescans of the pool's lost minima (13 %)
and the tiles (14 %). So the queue is filled from the tiles (:func:`_tile_fill`): counted at
three consecutive selections at 2, 5, 20, 60, 120 and 180 M expansions (a scratch script), the
branch and bound opens 1-6 tiles and scores 7-273 cells, against 1,980-9,849 open cells for the
pass. Lockstep against the pass (``benchmarks/ab_kernel.py --rule astar-po``): 0.748 of its time
per expansion over 20-22 M (median of the turns 0.706), 0.625 over 60-62 M. The lost minima are
found from the tiles too (:func:`_refresh_tiles`): 0.890 of the time with the pass over 20-22 M
(turns 0.888), 0.847 over 60-62 M (turns 0.848).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.bits import greatest_below, least
from planner.po_flat_front import _lex_sort, _link_after, _unlink
from planner.po_flat_pool import (
    _SAFE_FAST,
    CLEAN,
    NCRIT,
    SCORE_SLACK,
    _approx_score,
    _exact_score,
    _first_at,
    _narrowed_window,
)
from planner.po_flat_queue import QCELL, QEND, QHEAD, QSC, QSWIN, QVALID, nq_fill, nq_note, nq_off
from planner.po_flat_tiles import BOUND, FILL_CELLS, FILL_RETRIES, FILL_SKIPS, tile_add, tile_dominator, tile_remove


@njit(cache=True, inline="always")
def _u_add(v: int, w: int, nxt: np.ndarray, prv: np.ndarray, upos: np.ndarray, nu: int, n: int) -> int:
    """List cell ``v`` in ``U`` under witness ``w`` (moving it from another witness's list if it has
    one); returns ``U``'s size."""
    if upos[v] >= 0:
        _unlink(nxt, prv, v)
    else:
        nu += 1
    _link_after(nxt, prv, n + w, v)
    upos[v] = w
    return nu


@njit(cache=True, inline="always")
def _u_remove(v: int, nxt: np.ndarray, prv: np.ndarray, upos: np.ndarray, nu: int) -> int:
    _unlink(nxt, prv, v)
    upos[v] = -1
    return nu - 1


@njit(cache=True, inline="always")
def _alone_at_a_minimum(v: int, cn: np.ndarray, lohi: np.ndarray, dirty: np.ndarray) -> bool:
    """Whether pool cell ``v`` alone attains a criterion's minimum (then nothing dominates it)."""
    for c in range(NCRIT):
        if not dirty[c] and lohi[2, c] == 1.0 and cn[v, c] == lohi[0, c]:
            return True
    return False


@njit(cache=True, _nrt=False)
def _tile_dominator(v: int, cn: np.ndarray, lohi: np.ndarray, dirty: np.ndarray, tl: tuple) -> int:
    """:func:`planner.po_box._dominator` through the tiles of the open cells off ``U`` (see :func:`_release`)."""
    if _alone_at_a_minimum(v, cn, lohi, dirty):
        return -1
    return tile_dominator(cn[v, 0], cn[v, 1], cn[v, 2], cn[v, 3], cn, tl)


@njit(cache=True, inline="always")
def _raise(v: int, cn: np.ndarray, hc: np.ndarray, hold: np.ndarray, stale: np.ndarray) -> None:
    """Front cell ``v`` raises the box where it exceeds it, and holds a stale maximum it reaches
    (no front cell exceeds a stale ``H_c``: it is the front's maximum or above it)."""
    for c in range(NCRIT):
        if cn[v, c] > hc[c, c] or (stale[c] and cn[v, c] == hc[c, c]):
            for k in range(NCRIT):
                hc[c, k] = cn[v, k]
            hold[c] = v
            stale[c] = False


@njit(cache=True, _nrt=False)
def _rescan_tiles(c: int, cn: np.ndarray, hc: np.ndarray, hold: np.ndarray, nxt: np.ndarray, prv: np.ndarray,
                  upos: np.ndarray, nu: int, n: int, lohi: np.ndarray, dirty: np.ndarray, tl: tuple) -> int:
    """:func:`_rescan` through the tiles of the open cells off ``U`` (every front cell is one of
    them): the cell at the largest upper corner in ``x_c``, checked; if dominated, it joins ``U``
    and leaves its tile (whose box is then made exact again), and the next is tried."""
    tmem, act, box, ti = tl[1], tl[4], tl[6], tl[7]
    while True:
        na = ti[0]
        if na == 0:  # an empty pool
            hold[c] = -1
            return nu
        top = greatest_below(box, NCRIT + c, na, np.inf)
        t = act[_first_at(box, NCRIT + c, 0, na, top)]
        i = 0
        while cn[tmem[t, i], c] != top:
            i += 1
        v = tmem[t, i]
        w = _tile_dominator(v, cn, lohi, dirty, tl)
        if w < 0:
            for k in range(NCRIT):
                hc[c, k] = cn[v, k]
            hold[c] = v
            return nu
        tile_remove(v, cn, tl)
        nu = _u_add(v, w, nxt, prv, upos, nu, n)


@njit(cache=True, _nrt=False)
def _release(v: int, cn: np.ndarray, lohi: np.ndarray, dirty: np.ndarray, hc: np.ndarray, hold: np.ndarray,
             stale: np.ndarray, nxt: np.ndarray, prv: np.ndarray, upos: np.ndarray, nu: int, n: int, tl: tuple,
             tmp: np.ndarray, qi: np.ndarray) -> int:
    """With the tiles: the cells ``v`` witnessed, checked again in lexicographic order of their
    criteria. The tiles hold the open cells off ``U``, which answer every check (a dominator in
    ``U`` is dominated by its witness, and so on to a cell off ``U``) once each cell of ``v``'s
    list that could dominate another, which comes before it in that order, has been placed: in
    ``U`` under a witness or in its tile. Returns ``U``'s size."""
    head = n + v
    nc = 0
    y = nxt[head]
    while y != head:
        tmp[nc] = y
        nc += 1
        y = nxt[y]
    nxt[head] = head
    prv[head] = head
    _lex_sort(tmp, nc, cn)
    for i in range(nc):
        y = tmp[i]
        upos[y] = -1  # off v's list (emptied above)
        nu -= 1
        w = _tile_dominator(y, cn, lohi, dirty, tl)
        if w >= 0:
            nu = _u_add(y, w, nxt, prv, upos, nu, n)
        else:  # on the front now
            _raise(y, cn, hc, hold, stale)
            tile_add(y, cn, tl)
            nq_note(y, qi)
    return nu


@njit(cache=True, inline="always")
def _queue_clear(p: int, pid: np.ndarray, upos: np.ndarray, qf: np.ndarray, qi: np.ndarray) -> bool:
    """Whether the queue of next choices' answer ``p`` (pool position) is the box rule's: the queue
    holds every front cell whose score is below its bound (the open cells above the box, which
    its bound may not cover, are dominated and never score below their front dominators), so its
    first entry is the choice unless another entry shares its score (a dominator would: the
    rule's tie) or the cell is listed in ``U``."""
    if qi[QVALID] == 0:
        return False
    head = qi[QHEAD]
    if qi[QCELL + 2 * head] != pid[p] or upos[pid[p]] >= 0:
        return False
    return head + 1 == qi[QEND] or qf[QSC + head + 1] != qf[QSC + head]


@njit(cache=True, inline="always")
def tiles_pay(count: int, tl: tuple) -> bool:
    """Whether the queue's next fill goes through the tiles (:func:`_tile_fill`) rather than a pass
    over the ``count`` open cells: while the cells of the tiles those fills opened (a moving
    average), at twice a pass's cost per cell, and a bound per active tile, at 3, cost less than
    the pass; else every ``ti[FILL_RETRIES]``-th fill (the tiles' boxes tighten and loosen as the
    search goes). A fill it declines is counted (``ti[FILL_SKIPS]``). The weight per cell is the
    lockstep's (``benchmarks/ab_kernel.py``; warm numba loops of one fill at fixed states had
    suggested 15, scratch): 2 took ``astar-po`` to 0.88-0.97 of its time on the goal map (5-7,
    20-22, 60-62 M expansions) and to 0.83-0.93 on the mars-like 1000x1000 map (1-3 and 3-5 M;
    the same tree against itself read 1.04); 1 read 1.06 there, 5 0.91-1.00. The weight per
    tile, 3 or 1, read the same."""
    ti = tl[7]
    if ti[FILL_SKIPS] >= ti[FILL_RETRIES] or 2 * ti[FILL_CELLS] // 16 + 3 * ti[0] < count:
        return True
    ti[FILL_SKIPS] += 1  # a fill by the pass (:func:`_tile_fill` sets it back to 0)
    return False


@njit(cache=True, fastmath=_SAFE_FAST, _nrt=False)
def _tile_bounds(box: np.ndarray, na: int, fr: np.ndarray, r0: float, r1: float, r2: float, r3: float) -> float:
    """A lower bound of the score of every member of each of the ``na`` active tiles, into
    ``box[BOUND]``: its lower corner's weighted sum (less than :data:`SCORE_SLACK` above the
    smallest score in rounding); returns the least. One vector pass (compiled apart for its fast
    math: the exact scores must not have it), and the least through the keys
    (:func:`planner.bits.least`)."""
    l0, l1, l2, l3 = fr[0, 0], fr[0, 1], fr[0, 2], fr[0, 3]
    for p in range(na):
        box[BOUND, p] = _approx_score(box, p, l0, l1, l2, l3, r0, r1, r2, r3)  # (rows 0-3: the lower corner)
    return least(box, BOUND, na)


@njit(cache=True, _nrt=False)
def _tile_fill(pid: np.ndarray, pord: np.ndarray, pos: np.ndarray, x: np.ndarray, fr: np.ndarray, r0: float,
               r1: float, r2: float, r3: float, cand: np.ndarray, score: np.ndarray, qf: np.ndarray, qx: np.ndarray,
               qi: np.ndarray, tl: tuple) -> int:
    """Pool position of the selection when the queue of next choices has none, and the queue filled,
    by branch and bound over the tiles of the open cells off ``U`` instead of a vector pass over the
    open list (:func:`planner.po_flat_pool._scan_fill`): those cells include the whole front, so
    the least score among them is the pool's, and every front cell within the scans' window of it.

    The tile of the smallest bound (its lower corner's weighted sum) is opened first, then every
    tile whose bound is within the window of the least score so far; the members within the window
    are scored exactly (``cand``, ``score``: their pool positions and scores; the others screened out by
    the weighted sum, exact to about 1e-14, against :data:`SCORE_SLACK`), the window narrowed
    sixteen-fold while more than :data:`planner.po_flat_pool.FILL_CAP` lie within it, as in the vector
    pass's fill (:func:`planner.po_flat_pool._narrowed_window`)."""
    tmem, tcnt, act, box, na = tl[1], tl[2], tl[4], tl[6], tl[7][0]
    first = _first_at(box, BOUND, 0, na, _tile_bounds(box, na, fr, r0, r1, r2, r3))
    window = qf[QSWIN]
    kept = 0
    opened = 0
    best_p = -1
    best_score = np.inf
    for k in range(na + 1):
        p = first if k == 0 else k - 1
        if k > 0 and (p == first or box[BOUND, p] > best_score + window + SCORE_SLACK):
            continue
        t = act[p]
        opened += tcnt[t]
        for j in range(tcnt[t]):
            i = pos[tmem[t, j]]
            approx = _approx_score(x, i, fr[0, 0], fr[0, 1], fr[0, 2], fr[0, 3], r0, r1, r2, r3)
            if approx > best_score + window + SCORE_SLACK:  # (within 1e-14 of the exact score)
                continue
            sc = _exact_score(x, i, fr)
            if sc <= best_score + window:
                cand[kept] = i
                score[kept] = sc
                kept += 1
                if best_p < 0 or sc < best_score or (sc == best_score and pord[i] < pord[best_p]):
                    best_p = i
                    best_score = sc
    ti = tl[7]
    ti[FILL_CELLS] += (16 * opened - ti[FILL_CELLS]) // 4
    ti[FILL_SKIPS] = 0
    window = _narrowed_window(score, kept, best_score, window)
    if window > 0.0:
        nq_fill(best_score, x, pid, pord, fr, cand, score, kept, SCORE_SLACK, window, qf, qx, qi)
    else:
        nq_off(qi)
    return max(best_p, 0)


@njit(cache=True, _nrt=False)
def _refresh_tiles(cn: np.ndarray, lohi: np.ndarray, dirty: np.ndarray, nxt: np.ndarray, tl: tuple,
                   tmp: np.ndarray) -> None:
    """:func:`planner.po_flat_pool._refresh` of the box kernel's pool (its minima only) from the
    tiles instead of a pass over the open list. A criterion's minimum over the open cells is the
    tiles' least lower corner: a cell of ``U`` is dominated by its witness, and so on down to a
    cell off ``U``. The cells at it are those of the tiles at it and, in the lists of the cells
    at it, the cells of ``U`` at it (a cell of ``U`` at the minimum has its witness there too),
    and so on down their lists (``tmp``: the stack of cells whose lists are still to walk)."""
    tmem, tcnt, act, box, na = tl[1], tl[2], tl[4], tl[6], tl[7][0]
    n = cn.shape[0]  # (the lists' sentinels: n + cell)
    for c in range(NCRIT):
        if dirty[c] == CLEAN:
            continue
        low = least(box, c, na)
        top = 0
        for p in range(na):
            if box[c, p] == low:
                t = act[p]
                for j in range(tcnt[t]):
                    if cn[tmem[t, j], c] == low:
                        tmp[top] = tmem[t, j]
                        top += 1
        at = 0
        while top > 0:
            top -= 1
            at += 1
            head = n + tmp[top]
            y = nxt[head]
            while y != head:
                if cn[y, c] == low:
                    tmp[top] = y
                    top += 1
                y = nxt[y]
        lohi[0, c] = low
        lohi[2, c] = at
        dirty[c] = CLEAN
