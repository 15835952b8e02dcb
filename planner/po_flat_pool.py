"""The selection pool of the flat kernel (:mod:`planner.po_flat`): members' criteria in dense
columns, their exact ranges, entry and removal, and the paper's selection over them; and the
small steps of an expansion that the front kernel and the box kernel (:mod:`planner.po_box`) share
(a cell opened, a cell relaxed, the selected cell's neighbourhood prefetched)."""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.bits import INF_BITS, bits_float, prefetch
from planner.bits import order_key as _okey
from planner.po_flat_index import CRIT, VALID, ix_insert, ix_move, ix_ready, ix_remove
from planner.po_flat_index_query import ix_candidates, ix_range
from planner.po_flat_queue import (
    NQ_MOVED,
    NQ_OFF,
    QFROM,
    QNPEND,
    QPENDS,
    QSWIN,
    QT,
    QWIN,
    norm_term,
    nq_fill,
    nq_first,
    nq_keep,
    nq_note,
    nq_off,
    nq_rescore,
    nq_sort,
    nq_state,
)
from planner.po_reference import MODE_MATLAB

#: Criteria columns of the pool (``g, h, e, s``).
NCRIT = 4
#: The index's pruning slack: twice :data:`SCORE_SLACK`, so no member within it of the smallest is lost.
PRUNE_SLACK = 2e-8
#: Members whose approximate score is within this (plus :data:`KEY_ROUNDING`) of the smallest are
#: scored exactly; larger than twice the approximation's error (about 1e-14) plus the key rounding.
SCORE_SLACK = 1e-8
#: Low bits of a score key that hold the member's position (:func:`_min_key`).
INDEX_BITS = 20
_INDEX_MASK = (1 << INDEX_BITS) - 1
#: Largest amount a key rounds a score (in [0, 4]) down: ``2**INDEX_BITS`` ulps of 4.
KEY_ROUNDING = 2.0**INDEX_BITS * 2.0**-50
#: Fast-math flags that let the scans vectorise without changing what they compute here: no NaN or
#: inf among the criteria, and no re-association (each term keeps its ``(x - lo) * r`` form).
_SAFE_FAST = {"nnan", "ninf", "nsz", "contract"}
#: ``dirty`` states of a column (:func:`_pool_add`, :func:`_pool_remove`, :func:`_refresh`).
CLEAN, LOW_LOST, RANGE_LOST = 0, 1, 2


@njit(cache=True, _nrt=False)  # called, not inlined: see "Compile time" in planner.po_flat
def _column_range(xbits: np.ndarray, c: int, count: int, lohi: np.ndarray) -> None:
    """Exact min and max of column ``c`` over the ``count`` members into ``lohi[:2, c]`` and how many
    members attain each into ``lohi[2:, c]``: vector passes over the integer keys of the doubles
    (``xbits``: the int64 view of x)."""
    lo = np.int64(INF_BITS)
    hi = -np.int64(INF_BITS)
    for i in range(count):
        kx = _okey(xbits[c, i])
        lo = min(kx, lo)
        hi = max(kx, hi)
    nlo = np.int64(0)
    nhi = np.int64(0)
    for i in range(count):
        kx = _okey(xbits[c, i])
        nlo += np.int64(kx == lo)
        nhi += np.int64(kx == hi)
    lohi[0, c] = bits_float(_okey(lo))
    lohi[1, c] = bits_float(_okey(hi))
    lohi[2, c] = nlo
    lohi[3, c] = nhi


@njit(cache=True, fastmath=_SAFE_FAST, inline="always")
def _approx_score(x: np.ndarray, i: int, l0: float, l1: float, l2: float, l3: float, r0: float, r1: float,
                  r2: float, r3: float) -> float:
    """Approximate normalised sum of member ``i`` over minima ``l`` and inverse spans ``r`` (exact to about
    1e-14)."""
    return (x[0, i] - l0) * r0 + (x[1, i] - l1) * r1 + (x[2, i] - l2) * r2 + (x[3, i] - l3) * r3


@njit(cache=True, fastmath=_SAFE_FAST, inline="always")
def _approx_scores(x: np.ndarray, count: int, lohi: np.ndarray, r0: float, r1: float, r2: float,
                   r3: float, buf: np.ndarray) -> None:
    """``buf[i]`` = :func:`_approx_score` of every member: one vector pass (the minima read once, before)."""
    l0, l1, l2, l3 = lohi[0, 0], lohi[0, 1], lohi[0, 2], lohi[0, 3]
    for i in range(count):
        buf[i] = _approx_score(x, i, l0, l1, l2, l3, r0, r1, r2, r3)


@njit(cache=True, inline="always")
def _min_key(bits: np.ndarray, count: int) -> int:
    """Smallest key ``(bits[i] with the low INDEX_BITS replaced by i)`` of ``count`` non-negative
    doubles (``bits``: their int64 view): one vector pass. Non-negative doubles order as their bits
    do, so the key orders the members by their value rounded down by at most
    :data:`KEY_ROUNDING`, then by position. (The smallest double taken in the scores' own pass
    instead, with a count of the near ones and the last of their positions in a second, is a
    pass fewer, but numba does not vectorise that minimum: ``benchmarks/ab_kernel.py --rule
    astar-po`` read 1.727 over expansions 1-3 M.)"""
    k1 = np.int64(INF_BITS)
    for i in range(count):
        key = (bits[i] & ~_INDEX_MASK) | (i & _INDEX_MASK)
        k1 = min(key, k1)
    return k1


@njit(cache=True, fastmath=_SAFE_FAST, inline="always")
def _count_at_most(buf: np.ndarray, count: int, limit: float) -> int:
    """Members with ``buf[i] <= limit``: one vector pass."""
    n = 0
    for i in range(count):
        n += np.int64(buf[i] <= limit)
    return n


@njit(cache=True, inline="always")
def _first_at(x: np.ndarray, r: int, start: int, count: int, value: float) -> int:
    """The first position from ``start`` with ``x[r, p] == value`` (``count`` if none): one vector pass."""
    best = np.int64(0)
    for i in range(start, count):
        best = max(best, (count - i) * np.int64(x[r, i] == value))
    return count - best


@njit(cache=True, inline="always")
def _exact_score(x: np.ndarray, i: int, lohi: np.ndarray) -> float:
    """The reference's score of member ``i``: ``sum((x - lo) / span)`` over the criteria with a span
    (:func:`planner.po_flat_queue.norm_term`)."""
    score = 0.0
    for c in range(NCRIT):
        score += norm_term(x[c, i], lohi[0, c], lohi[1, c] - lohi[0, c])
    return score


@njit(cache=True, inline="always")
def _refresh(xbits: np.ndarray, count: int, lohi: np.ndarray, dirty: np.ndarray, ix: tuple) -> None:
    """Recompute the ranges of the columns whose last member at an extreme left (the index's
    criterion from its extreme buckets while the index is valid)."""
    ixi = ix[4]
    for c in range(NCRIT):
        if dirty[c] != CLEAN:
            if ixi[VALID] != 0 and c == ixi[CRIT]:
                ix_range(c, lohi, ix)
            else:
                _column_range(xbits, c, count, lohi)
            dirty[c] = CLEAN


@njit(cache=True, inline="always")
def _inverse_span(lohi: np.ndarray, c: int) -> float:
    span = lohi[1, c] - lohi[0, c]
    return 1.0 / span if span > 0 else 0.0


@njit(cache=True, inline="always")
def _select(x: np.ndarray, xbits: np.ndarray, pid: np.ndarray, pord: np.ndarray, pos: np.ndarray, count: int,
            lohi: np.ndarray, dirty: np.ndarray, buf: np.ndarray, bufbits: np.ndarray, mode: int, ix: tuple) -> int:
    """The pool member the rule expands (see the module docstring); returns its cell.

    ``buf`` holds the approximate scores (pool-sized); ``pos`` the pool position of each cell (the
    queue of next choices checks its entries with it). ``xbits`` and ``bufbits`` are the int64 views
    of ``x`` and ``buf``, made once by the caller: a view made here would cost reference counting
    per call, and the vector passes need them (reading the same doubles through
    :func:`planner.bits.float_bits` measured 45 % slower: the loops no longer vectorise).
    """
    if count == 1:
        nq_off(ix[9])
        return pid[0]
    if mode == MODE_MATLAB:  # the smallest g, ties to the earliest entry
        best = 0
        for i in range(1, count):
            if x[0, i] < x[0, best] or (x[0, i] == x[0, best] and pord[i] < pord[best]):
                best = i
        return pid[best]
    _refresh(xbits, count, lohi, dirty, ix)
    r0, r1, r2, r3 = _inverse_span(lohi, 0), _inverse_span(lohi, 1), _inverse_span(lohi, 2), _inverse_span(lohi, 3)
    qf, qi = ix[7], ix[9]
    if not (r0 < np.inf and r1 < np.inf and r2 < np.inf and r3 < np.inf):
        nq_off(qi)
        return pid[_exact_argmin(x, pord, count, lohi, buf, np.inf, False)]  # a span below 2**-1024
    indexed = ix_ready(x, count, lohi, r0, r1, r2, r3, ix)
    queued = qf[QSWIN] > 0.0 and count >= qi[QFROM]
    if indexed or queued:  # the queue of next choices first (one call site: inlined once)
        p = _queue_select(x, pid, pord, pos, count, lohi, ix)
        if p >= 0:
            return pid[p]
    else:
        nq_off(qi)
    if indexed:
        return pid[_index_select(x, pid, pord, pos, count, lohi, r0, r1, r2, r3, buf, ix)]
    _approx_scores(x, count, lohi, r0, r1, r2, r3, buf)
    k1 = _min_key(bufbits, count)
    if queued:
        return pid[_scan_fill(x, pid, pord, count, lohi, buf, k1, ix[6][1], qf, ix[8], qi)]
    limit = bits_float(k1 & ~_INDEX_MASK) + KEY_ROUNDING + SCORE_SLACK  # every score that can be the smallest is below
    if count <= _INDEX_MASK + 1 and _count_at_most(buf, count, limit) == 1:
        return pid[k1 & _INDEX_MASK]  # the only member near the smallest score: the exact argmin
    return pid[_exact_argmin(x, pord, count, lohi, buf, limit, True)]


@njit(cache=True, inline="always")
def _queue_select(x: np.ndarray, pid: np.ndarray, pord: np.ndarray, pos: np.ndarray, count: int, lohi: np.ndarray,
                  ix: tuple) -> int:
    """Pool position of the queue of next choices' answer (:mod:`planner.po_flat_queue`: its
    entries scored again when the ranges moved, the members that entered since scored and kept),
    or -1 when it holds none (it is then off, to be filled by this selection)."""
    qf, qx, qi = ix[7], ix[8], ix[9]
    state = nq_state(lohi, SCORE_SLACK, qf, qi)
    if state == NQ_OFF:
        return -1
    if state == NQ_MOVED:  # the entries' scores with the new ranges
        nq_rescore(lohi, qf, qx, qi)
        nq_sort(qf, qx, qi)
    for k in range(qi[QNPEND]):  # the members that entered since the last selection
        v = qi[QPENDS + k]
        p = pos[v]
        if 0 <= p < count and pid[p] == v:
            s = _exact_score(x, p, lohi)
            if s < qf[QT]:
                nq_keep(s, p, x, pid, pord, qf, qx, qi)
    return nq_first(x, pid, pord, pos, count, qf, qx, qi)


@njit(cache=True, inline="always")
def _index_select(x: np.ndarray, pid: np.ndarray, pord: np.ndarray, pos: np.ndarray, count: int, lohi: np.ndarray,
                  r0: float, r1: float, r2: float, r3: float, buf: np.ndarray, ix: tuple) -> int:
    """Pool position of the selection through the score index (:mod:`planner.po_flat_index`) when
    the queue of next choices had none: the index's candidates within the queue's window, scored
    exactly, the least chosen (ties to the earliest entry) and the others queued."""
    hn, ixi, work, qf, qx, qi = ix[1], ix[4], ix[6], ix[7], ix[8], ix[9]
    b = ixi[CRIT]
    slack = max(PRUNE_SLACK, qf[QWIN])
    ncand, best = ix_candidates(lohi[0, b], lohi[1, b], (r0, r1, r2, r3)[b], slack, ix, buf)
    kept = 0
    best_p = -1
    best_score = np.inf
    for i in range(ncand):
        if buf[i] <= best + slack:
            p = hn[0, work[1, i]]
            sc = _exact_score(x, p, lohi)
            work[1, kept] = p
            buf[kept] = sc
            kept += 1
            if best_p < 0 or sc < best_score or (sc == best_score and pord[p] < pord[best_p]):
                best_p = p
                best_score = sc
    if qf[QWIN] > 0.0:
        nq_fill(best_score, x, pid, pord, lohi, work[1], buf, kept, SCORE_SLACK, qf[QWIN], qf, qx, qi)
    return best_p


#: Most members a scan's fill scores exactly: past it, the window is narrowed (:func:`_scan_fill`).
FILL_CAP = 64


@njit(cache=True, inline="always")
def _narrowed_window(buf: np.ndarray, count: int, floor: float, window: float) -> float:
    """``window`` narrowed sixteen-fold while more than :data:`FILL_CAP` of the ``count`` scores in
    ``buf`` lie within it of ``floor`` (down to 0: none but the smallest kept)."""
    while window > 0.0 and _count_at_most(buf, count, floor + window) > FILL_CAP:
        window = window / 16.0 if window > 1e-7 else 0.0
    return window


@njit(cache=True, _nrt=False)  # called, not inlined: see "Compile time" in planner.po_flat
def _scan_fill(x: np.ndarray, pid: np.ndarray, pord: np.ndarray, count: int, lohi: np.ndarray, buf: np.ndarray,
               k1: int, cand: np.ndarray, qf: np.ndarray, qx: np.ndarray, qi: np.ndarray) -> int:
    """Pool position of the selection from a vector pass (``buf``: the approximate scores, ``k1``
    their smallest key), and the queue of next choices filled from it.

    Every member whose approximate score is within the scans' window of the smallest key (plus the
    rounding of keys and scores) is scored exactly: a superset of the members whose exact score is
    within the window of the least, less :data:`SCORE_SLACK`, which :func:`nq_fill` keeps. When more
    than :data:`FILL_CAP` members lie within it, the window is narrowed sixteen-fold (the queue then
    holds fewer, and ends sooner), down to none (the members that can be the smallest only).
    """
    floor = bits_float(k1 & ~_INDEX_MASK) + KEY_ROUNDING + SCORE_SLACK
    window = _narrowed_window(buf, count, floor, qf[QSWIN])
    limit = floor + window
    kept = 0
    best_p = -1
    best_score = np.inf
    for i in range(count):
        if buf[i] <= limit:
            sc = _exact_score(x, i, lohi)
            cand[kept] = i
            buf[kept] = sc  # kept <= i: this member's approximate score is read already
            kept += 1
            if best_p < 0 or sc < best_score or (sc == best_score and pord[i] < pord[best_p]):
                best_p = i
                best_score = sc
    if window > 0.0:
        nq_fill(best_score, x, pid, pord, lohi, cand, buf, kept, SCORE_SLACK, window, qf, qx, qi)
    else:
        nq_off(qi)
    return max(best_p, 0)


@njit(cache=True, inline="always")
def _exact_argmin(x: np.ndarray, pord: np.ndarray, count: int, lohi: np.ndarray, buf: np.ndarray,
                  limit: float, screened: bool) -> int:
    """Position of the member with the smallest exact score (ties to the earliest entry), among the
    members with ``buf[i] <= limit`` when ``screened``, else among all (the first when no score is
    below infinity, which finite criteria exclude: never an index outside the pool)."""
    best = -1
    best_score = np.inf
    for i in range(count):
        if not screened or buf[i] <= limit:
            s = _exact_score(x, i, lohi)
            if s < best_score or (s == best_score and pord[i] < pord[best]):
                best = i
                best_score = s
    return max(best, 0)


@njit(cache=True, inline="always")
def _pool_add(v: int, cn: np.ndarray, order_of: np.ndarray, x: np.ndarray, pid: np.ndarray,
              pord: np.ndarray, pos: np.ndarray, count: int, lohi: np.ndarray, dirty: np.ndarray, ix: tuple,
              maxima: bool = True) -> int:
    """Append cell ``v`` to the pool; returns the new count.

    ``lohi`` rows: each column's min, max, and the number of members at the min and at the max.
    ``dirty[c]``: :data:`CLEAN`; :data:`LOW_LOST` when the last member at the min has left (every
    member is then above ``lohi[0, c]``, so a cell entering at or below it is the only one at the
    new min, and the column is clean again; the max is still kept); :data:`RANGE_LOST` when the last
    member at the max has left. A column not clean is rescanned before the next choice
    (:func:`_refresh`). ``maxima=False`` (the box kernel, whose maxima are the front's,
    :mod:`planner.po_box`) keeps the minima only.
    """
    for c in range(NCRIT):
        val = cn[v, c]
        x[c, count] = val
        state = dirty[c]
        if state == CLEAN:
            if count == 0 or val < lohi[0, c]:
                lohi[0, c] = val
                lohi[2, c] = 1.0
            elif val == lohi[0, c]:
                lohi[2, c] += 1.0
        elif state == LOW_LOST and val <= lohi[0, c]:
            lohi[0, c] = val
            lohi[2, c] = 1.0
            dirty[c] = CLEAN
        if maxima and state != RANGE_LOST:
            if count == 0 or val > lohi[1, c]:
                lohi[1, c] = val
                lohi[3, c] = 1.0
            elif val == lohi[1, c]:
                lohi[3, c] += 1.0
    pid[count] = v
    pord[count] = order_of[v]
    pos[v] = count
    ix_insert(v, count, cn, ix)
    nq_note(v, ix[9])
    return count + 1


@njit(cache=True, inline="always")
def _pool_remove(v: int, x: np.ndarray, pid: np.ndarray, pord: np.ndarray, pos: np.ndarray,
                 count: int, lohi: np.ndarray, dirty: np.ndarray, ix: tuple, maxima: bool = True) -> int:
    """Remove cell ``v`` from the pool (the last member fills its place); returns the new count
    (``dirty``, ``maxima``: see :func:`_pool_add`)."""
    p = pos[v]
    ix_remove(p, ix)
    for c in range(NCRIT):
        if dirty[c] != RANGE_LOST:
            val = x[c, p]
            if val == lohi[0, c]:  # (never when LOW_LOST: every member is above it then)
                lohi[2, c] -= 1.0
                if lohi[2, c] == 0.0:
                    dirty[c] = LOW_LOST
            if maxima and val == lohi[1, c]:
                lohi[3, c] -= 1.0
                if lohi[3, c] == 0.0:
                    dirty[c] = RANGE_LOST
    last = count - 1
    if p != last:
        for c in range(NCRIT):
            x[c, p] = x[c, last]
        w = pid[last]
        pid[p] = w
        pord[p] = pord[last]
        pos[w] = p
        ix_move(last, p, ix)
    pos[v] = -1
    return last


@njit(cache=True, inline="always")
def _opened(j: int, counter: int, m: int, order_of: np.ndarray, state: np.ndarray) -> tuple[int, int]:
    """Cell ``j`` opens (new, or closed and reopened): its entry order; the counter and open count."""
    counter += 1
    order_of[j] = counter
    state[j] = 1
    return counter, m + 1


@njit(cache=True, inline="always")
def _relaxed(j: int, q: int, d: int, ng: float, g: np.ndarray, parent: np.ndarray, cn: np.ndarray,
             h: np.ndarray, e: np.ndarray, s_in: np.ndarray, use_solar: bool) -> None:
    """Cell ``j`` is reached from ``q`` by move ``d`` at cost ``ng``: its cost, parent and criteria."""
    g[j] = ng
    parent[j] = q
    cn[j, 0] = ng
    cn[j, 1] = h[j]
    cn[j, 2] = e[j]
    cn[j, 3] = s_in[q, d] if use_solar else 0.0


@njit(cache=True, inline="always")
def _prefetch_around(q: int, width: int, succ: np.ndarray, g: np.ndarray, state: np.ndarray) -> None:
    """With a grid ``width`` (0: none), ask the cache for the selected cell's successors, its cost
    and the costs and states of the rows above and below, while the pool lets the cell go (on large
    maps they are cache misses, which the pool's work then hides)."""
    if width > 0:
        prefetch(succ, succ.shape[1] * q)
        prefetch(g, q)
        if q >= width:
            prefetch(g, q - width)
            prefetch(state, q - width)
        if q + width < succ.shape[0]:
            prefetch(g, q + width)
            prefetch(state, q + width)
