"""Spatial tiles over the Pareto front of the flat kernel (:mod:`planner.po_flat_front`): the front's
cells grouped by square tiles of the grid, each tile with the bounding box of its members' criteria,
so that a dominance query visits only the tiles whose box can hold an answer.

The front of a large search lies along the open list's wavefront, and cells near each other on it
have close criteria: a tile's box is tight, and a query vector ``a`` can be dominated only by a
member of a tile whose lower corner is ``<= a`` everywhere, and can dominate only members of a tile
whose upper corner is ``>= a`` everywhere. On the 1000x1000 goal map of
``benchmarks/bench_scale.py`` with a front of 867-1,366 cells, tiles of 16x16 cells leave 1.3-2.6
tiles (13-21 members) for the first question and about one tile (7-11 members) for the second,
against the whole front for a pass over it; buckets of 16 of the front sorted by ``g`` leave 33-75
members for either (``python -m benchmarks.bench_front_tiles --study``). Small fronts (60-190 cells
on ``mars``) are passed over whole: the tiles hold the front from :data:`TILES_FROM` cells on
(:func:`tiles_follow`). Tiles are 32x32 cells (:data:`TILE`): a query's vector pass reads every
active tile's box, and later in the goal map's search the front spreads over some 400 tiles of
16x16 cells (at 20 M expansions) for one tile opened per query (0.97, with 4.6 members, a counting
copy of this module). Against 16x16, ``benchmarks/ab_kernel.py --rule astar-po`` read 1.022 over
expansions 3-6 M, 0.896 over 20-22 M, 0.861 over 60-62 M and 0.973 over 120-122 M (the search
ends at 211.6 M); the whole goal search (``bench_scale --goals-only``, one run each, spread by
the machine) read 9.88x and 11.17x ``astar``'s cost per expansion. 64x64 tiles read 0.964 of
32x32's over 60-62 M (9.65x for the whole search), but 1.35 and 1.11 of 32x32's on the
mars-like 1000x1000 map (expansions 2-4 M and 4.5-6.5 M), where 32x32 read 0.944 of 16x16's.
(Tiles made wider mid-search, 16 to 32 to 64 or 128 as the active ones passed 200 or 100, read
10.38x and 10.64x, no better than fixed 32x32: not kept.) The functions that keep and query the
tiles are compiled as calls, not inlined into the kernel: inlined (twice, at both of its front
removals) they made the small searches on ``mars`` slower even where the tiles never fill.

Which cells answer does not depend on the tiles (any partition of the cells gives the same sets),
so the tiles change no choice of the search. The grid's width is read off the successor table
(:func:`grid_width`); any width gives a valid partition, a wrong one only looser boxes.

State (:func:`new_tiles`): ``(tof, tmem, tcnt, tslot, act, apos, box, ti, flags, words)`` with
``tof[v]`` the tile of cell ``v``, ``tmem[t, :tcnt[t]]`` the member cells of tile ``t`` and
``tslot[v]`` the slot of ``v`` there, ``act[:ti[0]]`` the tiles with members and ``apos[t]`` the
position of ``t`` there, ``box[:4, p]`` / ``box[4:8, p]`` the exact lower / upper corner of the
active tile at position ``p`` (columns by position, so one vector pass tests every box;
``box[BOUND]`` is scratch), ``ti[1]`` the front size from which the tiles hold the front, ``ti[2]``
whether they do, ``ti[3:6]`` the box kernel's choice of fill (:data:`FILL_CELLS` ...,
:func:`planner.po_box_large.tiles_pay`), and ``flags`` (with its int64 view ``words``, eight flags
a word) the boxes a query has to open.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.grid import offset_index
from planner.po_flat_pool import _SAFE_FAST, NCRIT

#: Side of a tile in cells (see the module docstring for why 32).
TILE = 32
#: Row of the tiles' ``box`` that holds each active tile's bound in a search over them (scratch:
#: :func:`planner.po_box_large._tile_fill`).
BOUND = 2 * NCRIT


def grid_width(succ: np.ndarray) -> int:
    """Width of the grid whose successor table is ``succ``: the offset of any downward move, or the
    number of cells when there is none (a single row, or no cell with a free cell below it)."""
    down = offset_index(1, 0)
    rows = np.flatnonzero(succ[:, down] >= 0) if succ.shape[0] else np.empty(0, np.int64)
    if len(rows) == 0:
        return max(int(succ.shape[0]), 1)
    return int(succ[rows[0], down] - rows[0])


#: The box kernel's queue fills by the open list's pass between two by the tiles, at most, while the
#: tiles do not pay (:func:`planner.po_box_large.tiles_pay`; 0: always the tiles, as tests ask).
FILL_RETRY = 32
#: ``ti`` slots of :func:`planner.po_box_large.tiles_pay`: the moving average of the cells in the
#: tiles a fill from the tiles opened (times 16), the fills by the pass since the last by the tiles,
#: and how many of those make it try the tiles again.
FILL_CELLS, FILL_SKIPS, FILL_RETRIES = 3, 4, 5
#: Front size from which dominance queries go through the tiles instead of one pass over the front
#: (:mod:`planner.po_flat_front`).
TILES_FROM = 256


def new_tiles(n: int, width: int, tiles_from: int = TILES_FROM, side: int = TILE,
              fill_retry: int = FILL_RETRY) -> tuple:
    """Empty tiles of ``side`` x ``side`` cells for ``n`` cells of a grid ``width`` cells wide;
    queries use them from fronts of ``tiles_from`` cells on (``ti[1]``). (Tests use small sides, so
    that their small grids span many tiles.)"""
    width = max(int(width), 1)
    side = max(int(side), 1)
    cells = np.arange(n, dtype=np.int64)
    cols = (width + side - 1) // side
    tof = ((cells // width) // side * cols + (cells % width) // side).astype(np.int32)
    ntiles = int(tof.max()) + 1 if n else 1
    flags = np.zeros((2, (ntiles + 7) // 8 * 8), np.int8)
    ti = np.zeros(FILL_RETRIES + 1, np.int64)  # the slots of the module docstring
    ti[1], ti[FILL_RETRIES] = tiles_from, fill_retry
    return (tof, np.empty((ntiles, side * side), np.int32), np.zeros(ntiles, np.int32), np.empty(n, np.int32),
            np.empty(ntiles, np.int32), np.full(ntiles, -1, np.int32), np.empty((BOUND + 1, ntiles)),
            ti, flags, flags.view(np.int64))


@njit(cache=True, inline="always")
def tiles_live(tl: tuple) -> bool:
    """Whether the tiles hold the front (and are kept with it, and answer its queries)."""
    return tl[7][2] != 0


@njit(cache=True, inline="always")
def tiles_due(count: int, tl: tuple) -> bool:
    """Whether a front of ``count`` cells should fill (or empty) the tiles (:func:`tiles_follow`)."""
    ti = tl[7]
    return count >= ti[1] if ti[2] == 0 else count < ti[1] // 2


@njit(cache=True)
def tiles_follow(count: int, pid: np.ndarray, cn: np.ndarray, tl: tuple) -> None:
    """Fill the tiles with the front (pool members ``pid[:count]``) once it reaches ``ti[1]`` cells,
    and empty them when it falls below half of that: small fronts pay neither the queries nor the
    upkeep. Called only when :func:`tiles_due` says so (a call per entering cell would cost the small
    searches)."""
    ti = tl[7]
    if ti[2] == 0:
        if count >= ti[1]:
            for i in range(count):
                tile_add(pid[i], cn, tl)
            ti[2] = 1
    elif count < ti[1] // 2:
        tcnt, act, apos = tl[2], tl[4], tl[5]
        for p in range(ti[0]):
            tcnt[act[p]] = 0
            apos[act[p]] = -1
        ti[0] = 0
        ti[2] = 0


@njit(cache=True)
def tile_add(v: int, cn: np.ndarray, tl: tuple) -> None:
    """Cell ``v`` (criteria ``cn[v]``) joins its tile."""
    tof, tmem, tcnt, tslot, act, apos, box, ti = tl[0], tl[1], tl[2], tl[3], tl[4], tl[5], tl[6], tl[7]
    t = tof[v]
    k = tcnt[t]
    tmem[t, k] = v
    tslot[v] = k
    tcnt[t] = k + 1
    if k == 0:
        p = ti[0]
        act[p] = t
        apos[t] = p
        ti[0] = p + 1
        for c in range(NCRIT):
            box[c, p] = cn[v, c]
            box[NCRIT + c, p] = cn[v, c]
    else:
        p = apos[t]
        for c in range(NCRIT):
            box[c, p] = min(box[c, p], cn[v, c])
            box[NCRIT + c, p] = max(box[NCRIT + c, p], cn[v, c])


@njit(cache=True)
def tile_remove(v: int, cn: np.ndarray, tl: tuple) -> None:
    """Cell ``v`` leaves its tile; the tile's box is recomputed in each criterion where ``v`` was on
    its edge and the box has a width (a criterion equal over the tile, such as the solar one on a
    map without it, stays as it is), and a tile left empty leaves the active list (the last active
    tile takes its position)."""
    tof, tmem, tcnt, tslot, act, apos, box, ti = tl[0], tl[1], tl[2], tl[3], tl[4], tl[5], tl[6], tl[7]
    t = tof[v]
    last = tcnt[t] - 1
    u = tmem[t, last]
    k = tslot[v]
    tmem[t, k] = u
    tslot[u] = k
    tcnt[t] = last
    p = apos[t]
    if last == 0:
        q = ti[0] - 1
        tq = act[q]
        act[p] = tq
        apos[tq] = p
        for c in range(2 * NCRIT):
            box[c, p] = box[c, q]
        apos[t] = -1
        ti[0] = q
        return
    for c in range(NCRIT):
        val = cn[v, c]
        if box[c, p] == box[NCRIT + c, p] or (val != box[c, p] and val != box[NCRIT + c, p]):
            continue
        lo = cn[tmem[t, 0], c]
        hi = lo
        for i in range(1, last):
            y = cn[tmem[t, i], c]
            lo = min(lo, y)
            hi = max(hi, y)
        box[c, p] = lo
        box[NCRIT + c, p] = hi


@njit(cache=True, fastmath=_SAFE_FAST, inline="always")
def _candidates(a0: float, a1: float, a2: float, a3: float, tl: tuple, down: bool) -> int:
    """One vector pass over the active boxes: ``flags[0, p]`` = whether the lower corner of the box at
    position ``p`` is ``<= a`` everywhere and (with ``down``) ``flags[1, p]`` = whether its upper
    corner is ``>= a`` everywhere; the flags past the last box, up to a multiple of 8, are cleared.
    Returns the number of 8-flag words to read (:func:`_visit`)."""
    box, ti, fl = tl[6], tl[7], tl[8]
    na = ti[0]
    for p in range(na):
        lo = max(max(box[0, p] - a0, box[1, p] - a1), max(box[2, p] - a2, box[3, p] - a3))
        fl[0, p] = np.int8(lo <= 0.0)
        if down:
            hi = min(min(box[4, p] - a0, box[5, p] - a1), min(box[6, p] - a2, box[7, p] - a3))
            fl[1, p] = np.int8(hi >= 0.0)
    words = (na + 7) // 8
    for p in range(na, words * 8):
        fl[0, p] = 0
        fl[1, p] = 0
    return words


@njit(cache=True, inline="always")
def _signs(cn: np.ndarray, u: int, a0: float, a1: float, a2: float, a3: float) -> tuple[float, float]:
    """Largest and smallest difference ``cn[u] - a`` (their signs decide dominance, as in
    :func:`planner.po_flat_front._probe`)."""
    d0 = cn[u, 0] - a0
    d1 = cn[u, 1] - a1
    d2 = cn[u, 2] - a2
    d3 = cn[u, 3] - a3
    return max(max(d0, d1), max(d2, d3)), min(min(d0, d1), min(d2, d3))


@njit(cache=True, inline="always")
def _visit(words: int, row: int, a0: float, a1: float, a2: float, a3: float, cn: np.ndarray, tl: tuple,
           out: np.ndarray) -> int:
    """The members of the tiles flagged in ``flags[row]``: with ``row`` 0 the first that dominates
    ``a`` (-1 if none), with ``row`` 1 the number of those ``a`` dominates, written to ``out``."""
    tmem, tcnt, act, fl, fw = tl[1], tl[2], tl[4], tl[8], tl[9]
    d = np.int64(0)
    for k in range(words):
        if fw[row, k] == 0:
            continue
        for p in range(8 * k, 8 * k + 8):
            if fl[row, p] == 0:
                continue
            t = act[p]
            for i in range(tcnt[t]):
                u = tmem[t, i]
                hi, lo = _signs(cn, u, a0, a1, a2, a3)
                if row == 0:
                    if (np.int64(hi <= 0.0) & np.int64(lo < 0.0)) != 0:
                        return u
                else:
                    out[d] = u
                    d += np.int64(lo >= 0.0) & np.int64(hi > 0.0)
    return -1 if row == 0 else d


@njit(cache=True)
def tile_dominator(a0: float, a1: float, a2: float, a3: float, cn: np.ndarray, tl: tuple) -> int:
    """A front cell that dominates ``a``, or -1."""
    return _visit(_candidates(a0, a1, a2, a3, tl, False), 0, a0, a1, a2, a3, cn, tl, tl[3])  # row 0 writes no out


@njit(cache=True)
def tile_query(a0: float, a1: float, a2: float, a3: float, cn: np.ndarray, tl: tuple,
               out: np.ndarray) -> tuple[int, int]:
    """``(w, d)``: a front cell ``w`` that dominates ``a`` (-1 if none) and, when there is none, the
    ``d`` front cells that ``a`` dominates, written to ``out[:d]``."""
    words = _candidates(a0, a1, a2, a3, tl, True)
    w = _visit(words, 0, a0, a1, a2, a3, cn, tl, out)
    if w >= 0:
        return w, 0
    return -1, _visit(words, 1, a0, a1, a2, a3, cn, tl, out)
