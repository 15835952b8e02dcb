"""The Pareto front of the flat kernel's open list (:mod:`planner.po_flat`): one vector pass of sign
tests per dominance query, and the lists of the open cells each front cell dominates.

Which dominator an off-front cell is listed under changes no choice of the search (the front is
the open list's non-dominated set whatever the lists hold), only how often cells are re-checked;
the passes take the first one (:func:`_probe`). Measured on ``mars`` (``benchmarks/bench_astar_po.py``;
about 1.2 entries, 0.9-1.0 re-checks and 0.5 dominated cells removed per expansion, fronts of
60-190 members):

* the pass runs over the pool rounded up to :data:`_PAD` members, the free slots past it set to
  the probed vector (:func:`_scan`), so it has no scalar remainder (about 5 % of the search); a
  re-check only asks for a dominator, and its pass tests only the largest difference
  (:func:`_scan_up`; 0-5 %);
* a re-checked cell is first tested against the last front member and the previous re-checked
  cell's dominator (32 % of the re-checks end there at azimuth 70, 18 % at 250), and
  single-member tests are branch-free sign tests (:func:`_dominates_member`,
  :func:`_dominated_member`; the scan for the cells an entering cell dominates visits 2.5-4
  members per expansion);
* the first dominator instead of the last: 8 % fewer re-checks at sun azimuth 70, 1 % at 250.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.po_flat_pool import _SAFE_FAST, NCRIT, _pool_add, _pool_remove
from planner.po_flat_tiles import tile_add, tile_dominator, tile_query, tile_remove, tiles_due, tiles_follow, tiles_live


@njit(cache=True, fastmath=_SAFE_FAST, inline="always")
def _probe(x: np.ndarray, count: int, a0: float, a1: float, a2: float, a3: float,
           down: bool) -> tuple[int, int, int]:
    """One vector pass comparing the vector ``a`` with every member: ``(w, d, top)`` with ``w`` the
    position of a member that dominates ``a`` (the first one; -1 if none), ``d`` the number of
    members ``a`` dominates and ``top`` the position of the last of them (both only with ``down``).

    Dominance (weakly better everywhere, strictly somewhere) from the signs of the differences
    ``x - a``: ``fl(x - a)`` has the sign of ``x - a`` for finite doubles, so a member dominates
    ``a`` when the largest difference is ``<= 0`` and the smallest ``< 0``, and ``a`` dominates it
    when the smallest is ``>= 0`` and the largest ``> 0``.
    """
    best = np.int64(0)
    d = np.int64(0)
    top = np.int64(0)
    for i in range(count):
        d0 = x[0, i] - a0
        d1 = x[1, i] - a1
        d2 = x[2, i] - a2
        d3 = x[3, i] - a3
        hi = max(max(d0, d1), max(d2, d3))
        lo = min(min(d0, d1), min(d2, d3))
        best = max(best, (count - i) * (np.int64(hi <= 0.0) & np.int64(lo < 0.0)))
        if down:
            under = np.int64(lo >= 0.0) & np.int64(hi > 0.0)
            d += under
            top = max(top, (i + 1) * under)
    return count - best if best > 0 else -1, d, top - 1


@njit(cache=True, fastmath=_SAFE_FAST, inline="always")
def _signs(x: np.ndarray, i: int, a0: float, a1: float, a2: float, a3: float) -> tuple[float, float]:
    """Largest and smallest difference ``x[:, i] - a`` (see :func:`_probe`), without branches."""
    d0 = x[0, i] - a0
    d1 = x[1, i] - a1
    d2 = x[2, i] - a2
    d3 = x[3, i] - a3
    return max(max(d0, d1), max(d2, d3)), min(min(d0, d1), min(d2, d3))


@njit(cache=True, fastmath=_SAFE_FAST, inline="always")
def _dominated_member(x: np.ndarray, i: int, a0: float, a1: float, a2: float, a3: float) -> bool:
    """Whether the vector ``a`` dominates member ``i`` (one branch for the caller, not eight)."""
    hi, lo = _signs(x, i, a0, a1, a2, a3)
    return (np.int64(lo >= 0.0) & np.int64(hi > 0.0)) != 0


@njit(cache=True, fastmath=_SAFE_FAST, inline="always")
def _dominates_member(x: np.ndarray, i: int, a0: float, a1: float, a2: float, a3: float) -> bool:
    """Whether member ``i`` dominates the vector ``a``."""
    hi, lo = _signs(x, i, a0, a1, a2, a3)
    return (np.int64(hi <= 0.0) & np.int64(lo < 0.0)) != 0


#: The dominance pass runs over the pool rounded up to a multiple of this (two 4-double vectors).
_PAD = 8


@njit(cache=True, inline="always")
def _scan(x: np.ndarray, count: int, a0: float, a1: float, a2: float, a3: float,
          down: bool) -> tuple[int, int, int]:
    """:func:`_probe` over the ``count`` members without a scalar remainder: when the columns have
    room, the :data:`_PAD` slots past the last member are set to ``a`` (an equal vector neither
    dominates nor is dominated) and the pass runs over ``count`` rounded up to :data:`_PAD`.

    The slots written are past the pool, which never reads them (:func:`_pool_add` overwrites a
    slot when a member takes it).
    """
    if count + _PAD > x.shape[1]:
        return _probe(x, count, a0, a1, a2, a3, down)
    for k in range(count, count + _PAD):
        x[0, k] = a0
        x[1, k] = a1
        x[2, k] = a2
        x[3, k] = a3
    return _probe(x, (count + _PAD - 1) // _PAD * _PAD, a0, a1, a2, a3, down)


@njit(cache=True, fastmath=_SAFE_FAST, inline="always")
def _weak_dominator(x: np.ndarray, stop: int, a0: float, a1: float, a2: float, a3: float) -> int:
    """Position of the first member ``i < stop`` with ``x[:, i] <= a`` everywhere (-1 if none): the
    largest difference only, one vector pass."""
    best = np.int64(0)
    for i in range(stop):
        hi = max(max(x[0, i] - a0, x[1, i] - a1), max(x[2, i] - a2, x[3, i] - a3))
        best = max(best, (stop - i) * np.int64(hi <= 0.0))
    return stop - best if best > 0 else -1


#: Largest magnitude of the first criterion for which :func:`_scan_up` pads (its padding
#: ``a0 + 1 + |a0|`` and the differences to it stay finite).
_PAD_LIMIT = 1e300


@njit(cache=True, inline="always")
def _scan_up(x: np.ndarray, count: int, a0: float, a1: float, a2: float, a3: float) -> int:
    """Position of a member that dominates ``a`` (-1 if none); the first one, as :func:`_probe`.

    A pass over the largest difference only (:func:`_weak_dominator`, padded as :func:`_scan`
    but with the first criterion of the padding above ``a0``, so that it is not below ``a``
    everywhere); the member found is tested exactly, and only if it equals ``a`` does the full
    pass decide.
    """
    if count + _PAD > x.shape[1] or not abs(a0) < _PAD_LIMIT:
        return _probe(x, count, a0, a1, a2, a3, False)[0]
    p0 = a0 + 1.0 + abs(a0)
    for k in range(count, count + _PAD):
        x[0, k] = p0
        x[1, k] = a1
        x[2, k] = a2
        x[3, k] = a3
    w = _weak_dominator(x, (count + _PAD - 1) // _PAD * _PAD, a0, a1, a2, a3)
    if w < 0 or _dominates_member(x, w, a0, a1, a2, a3):
        return w
    return _probe(x, count, a0, a1, a2, a3, False)[0]  # an equal member came first


@njit(cache=True, inline="always")
def _link_after(nxt: np.ndarray, prv: np.ndarray, head: int, v: int) -> None:
    """Insert ``v`` right after ``head`` (a sentinel) in its circular list."""
    a = nxt[head]
    nxt[head] = v
    prv[v] = head
    nxt[v] = a
    prv[a] = v


@njit(cache=True, inline="always")
def _unlink(nxt: np.ndarray, prv: np.ndarray, v: int) -> None:
    a = prv[v]
    b = nxt[v]
    nxt[a] = b
    prv[b] = a


@njit(cache=True, inline="always")
def _join(v: int, cn: np.ndarray, order_of: np.ndarray, x: np.ndarray, pid: np.ndarray, pord: np.ndarray,
          pos: np.ndarray, count: int, lohi: np.ndarray, dirty: np.ndarray, ix: tuple, tl: tuple) -> int:
    """Cell ``v`` joins the front: the pool and its tile."""
    if tiles_live(tl):
        tile_add(v, cn, tl)
    return _pool_add(v, cn, order_of, x, pid, pord, pos, count, lohi, dirty, ix)


@njit(cache=True, inline="always")
def _absorb(f: int, cn: np.ndarray, x: np.ndarray, pid: np.ndarray, pord: np.ndarray, pos: np.ndarray,
            count: int, lohi: np.ndarray, dirty: np.ndarray, nxt: np.ndarray, prv: np.ndarray, n: int,
            head: int, ix: tuple, tl: tuple) -> int:
    """Front cell ``f``, dominated by the cell whose sentinel is ``head``, leaves the front (pool and
    tile) with its list into that cell's list."""
    if tiles_live(tl):
        tile_remove(f, cn, tl)
    count = _pool_remove(f, x, pid, pord, pos, count, lohi, dirty, ix)
    fh = n + f
    if nxt[fh] != fh:  # splice f's list into v's
        first = nxt[fh]
        last = prv[fh]
        after = nxt[head]
        nxt[head] = first
        prv[first] = head
        nxt[last] = after
        prv[after] = last
    _link_after(nxt, prv, head, f)
    return count


@njit(cache=True, inline="always")
def _front_enter(v: int, cn: np.ndarray, order_of: np.ndarray, x: np.ndarray, pid: np.ndarray,
                 pord: np.ndarray, pos: np.ndarray, count: int, lohi: np.ndarray, dirty: np.ndarray,
                 nxt: np.ndarray, prv: np.ndarray, n: int, tmp: np.ndarray, ix: tuple, tl: tuple) -> int:
    """Open cell ``v`` (criteria in ``cn[v]``) joins the front or the list of a front cell that
    dominates it; returns the new front size."""
    a0, a1, a2, a3 = cn[v, 0], cn[v, 1], cn[v, 2], cn[v, 3]
    if tiles_due(count, tl):
        tiles_follow(count, pid, cn, tl)
    if tiles_live(tl):
        w, d = tile_query(a0, a1, a2, a3, cn, tl, tmp)
    else:
        w, d, top = _scan(x, count, a0, a1, a2, a3, True)
        if w >= 0:
            w = pid[w]
        else:  # the dominated members' cells, descending from the last: absorbing one moves a
            k = 0  # member from above, where none is dominated, into its hole, so listing them
            i = top  # first and absorbing them in turn is what absorbing them while scanning was
            while k < d:
                if _dominated_member(x, i, a0, a1, a2, a3):
                    tmp[k] = pid[i]
                    k += 1
                i -= 1
    if w >= 0:
        _link_after(nxt, prv, n + w, v)
        pos[v] = -1
        return count
    head = n + v
    nxt[head] = head
    prv[head] = head
    for k in range(d):  # one call site each for the absorption and the joining: each is inlined once
        count = _absorb(tmp[k], cn, x, pid, pord, pos, count, lohi, dirty, nxt, prv, n, head, ix, tl)
    return _join(v, cn, order_of, x, pid, pord, pos, count, lohi, dirty, ix, tl)


@njit(cache=True, inline="always")
def _lex_less(cn: np.ndarray, a: int, b: int) -> bool:
    for c in range(NCRIT):
        if cn[a, c] != cn[b, c]:
            return cn[a, c] < cn[b, c]
    return False


#: Lists longer than this are sorted by :func:`_sort_long` (insertion sort while it stays cheap, else
#: merge sort, or heapsort without room for the merge's copy).
_SHORT_LIST = 24
#: Moves per member that :func:`_sort_long`'s insertion sort may make before it hands over.
_MOVES_PER_MEMBER = 6


@njit(cache=True, inline="always")
def _sift_down(a: np.ndarray, root: int, end: int, cn: np.ndarray) -> None:
    """Restore the max-heap (lexicographic) below ``root`` in ``a[:end]``."""
    while True:
        c = 2 * root + 1
        if c >= end:
            return
        if c + 1 < end and _lex_less(cn, a[c], a[c + 1]):
            c += 1
        if not _lex_less(cn, a[root], a[c]):
            return
        a[root], a[c] = a[c], a[root]
        root = c


@njit(cache=True, inline="always")
def _lex_sort(a: np.ndarray, nc: int, cn: np.ndarray) -> None:
    """Sort the cells ``a[:nc]`` by their criteria ``cn`` lexicographically, in place: insertion sort
    for the usual short lists, :func:`_sort_long` for the long ones (insertion sort is quadratic)."""
    if nc <= _SHORT_LIST:
        _insertion_sort(a, nc, cn, nc * nc)
        return
    _sort_long(a, nc, cn)


@njit(cache=True, inline="always")
def _insertion_sort(a: np.ndarray, nc: int, cn: np.ndarray, budget: int) -> bool:
    """Insertion sort of ``a[:nc]`` (lexicographic), stopped once it has made more than ``budget``
    moves; returns whether it finished."""
    for i in range(1, nc):
        z = a[i]
        j = i - 1
        while j >= 0 and _lex_less(cn, z, a[j]):
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = z
        budget -= i - 1 - j
        if budget < 0:
            return False
    return True


@njit(cache=True, _nrt=False)  # called, not inlined: see "Compile time" in planner.po_flat
def _sort_long(a: np.ndarray, nc: int, cn: np.ndarray) -> None:
    """:func:`_lex_sort` of a long list. A nearly sorted list (at most one descent in eight pairs)
    is insertion-sorted while that makes at most :data:`_MOVES_PER_MEMBER` moves per member (the
    lists a front cell releases on the goal map come so: :func:`_front_leave`); otherwise, with
    room in ``a`` for a second copy, a merge sort (:func:`_merge_sort`), else heapsort."""
    descents = 0
    for i in range(1, nc):
        descents += np.int64(_lex_less(cn, a[i], a[i - 1]))
    if 8 * descents <= nc and _insertion_sort(a, nc, cn, _MOVES_PER_MEMBER * nc):
        return
    if 2 * nc <= a.shape[0]:
        _merge_sort(a, nc, cn)
        return
    for root in range(nc // 2 - 1, -1, -1):
        _sift_down(a, root, nc, cn)
    for end in range(nc - 1, 0, -1):
        a[0], a[end] = a[end], a[0]
        _sift_down(a, 0, end, cn)


#: Runs that :func:`_merge_sort` insertion-sorts before it merges.
_RUN = 8


@njit(cache=True, inline="always")
def _merge_sort(a: np.ndarray, nc: int, cn: np.ndarray) -> None:
    """Stable merge sort of ``a[:nc]`` (lexicographic) with ``a[nc:2 nc]`` as the second copy: runs
    of :data:`_RUN` insertion-sorted, then merged bottom-up, each step of a merge a select between
    the two heads rather than a branch."""
    for lo in range(0, nc, _RUN):  # _insertion_sort made to take a range served here too, but its
        hi = min(lo + _RUN, nc)  # move count cost 2.6 % of astar-po's time on the mars-like 1000x1000 map
        for i in range(lo + 1, hi):
            z = a[i]
            j = i - 1
            while j >= lo and _lex_less(cn, z, a[j]):
                a[j + 1] = a[j]
                j -= 1
            a[j + 1] = z
    src = 0
    dst = nc
    width = _RUN
    while width < nc:
        for lo in range(0, nc, 2 * width):
            mid = min(lo + width, nc)
            hi = min(lo + 2 * width, nc)
            i = lo
            j = mid
            k = lo
            while i < mid and j < hi:
                x = a[src + i]
                y = a[src + j]
                right = _lex_less(cn, y, x)  # ties to the left run: stable
                a[dst + k] = y if right else x
                j += np.int64(right)
                i += 1 - np.int64(right)
                k += 1
            while i < mid:
                a[dst + k] = a[src + i]
                i += 1
                k += 1
            while j < hi:
                a[dst + k] = a[src + j]
                j += 1
                k += 1
        src, dst = dst, src
        width *= 2
    if src != 0:
        for k in range(nc):
            a[k] = a[src + k]


@njit(cache=True, inline="always")
def _front_leave(v: int, cn: np.ndarray, order_of: np.ndarray, x: np.ndarray, pid: np.ndarray,
                 pord: np.ndarray, pos: np.ndarray, count: int, lohi: np.ndarray, dirty: np.ndarray,
                 nxt: np.ndarray, prv: np.ndarray, n: int, tmp: np.ndarray, ix: tuple, tl: tuple) -> int:
    """Open cell ``v`` leaves the structure; the cells it held in its list are re-checked."""
    if pos[v] < 0:
        _unlink(nxt, prv, v)
        return count
    if tiles_live(tl):
        tile_remove(v, cn, tl)
    count = _pool_remove(v, x, pid, pord, pos, count, lohi, dirty, ix)
    head = n + v
    nc = 0
    y = prv[head]  # from the list's end: cells join a list at its head, mostly in ascending order
    while y != head:  # of their criteria, so read backwards the list is nearly sorted (on the goal map
        tmp[nc] = y  # at 20 M expansions, lists of more than 24 cells held 91 % of their pairs reversed)
        nc += 1
        y = prv[y]
    nxt[head] = head
    prv[head] = head
    _lex_sort(tmp, nc, cn)
    wl = -1  # the previous cell's dominator (a cell): front cells stay while cells only join
    for i in range(nc):
        z = tmp[i]
        a0, a1, a2, a3 = cn[z, 0], cn[z, 1], cn[z, 2], cn[z, 3]
        if count > 0 and _dominates_member(x, count - 1, a0, a1, a2, a3):  # often a cell just joined
            w = pid[count - 1]
        elif wl >= 0 and _dominates_member(x, pos[wl], a0, a1, a2, a3):
            w = wl
        elif tiles_live(tl):
            w = tile_dominator(a0, a1, a2, a3, cn, tl)
        else:
            w = _scan_up(x, count, a0, a1, a2, a3)
            if w >= 0:
                w = pid[w]
        if w >= 0:
            _link_after(nxt, prv, n + w, z)
            pos[z] = -1
            wl = w
        else:
            zh = n + z
            nxt[zh] = zh
            prv[zh] = zh
            count = _join(z, cn, order_of, x, pid, pord, pos, count, lohi, dirty, ix, tl)
    return count
