"""The flat kernel of ``astar-norm`` / ``astar-po`` / ``astar-po-matlab``: the selection pool (the
open list, or its Pareto front) held as dense criterion columns and scanned with vector instructions.

The searches' open lists are short compared with the grid (about 100 cells on ``mars``, 650 on the
1000x1000 goal map of ``benchmarks/bench_scale.py``; the front holds 60-80 % of them), so a scan of a
few contiguous columns beats any index over them. Every choice is the one of recomputing the front
and the normalisation from scratch (:func:`planner.po_reference.select`):

* **Pool** (:func:`_pool_add`, :func:`_pool_remove`): the members' criteria ``(g, h, e, s)`` in four
  contiguous columns (``s = 0`` without the solar criterion: a zero-range criterion contributes
  nothing to a score and never decides a dominance), their cells and entry orders beside them;
  removal moves the last member into the hole. The range ``[lo, hi]`` of each column is widened
  on entry and recomputed (one vector pass over the column) only when a member that attained it
  leaves.
* **Selection** (:func:`_select`): one vector pass computes every member's normalised sum with
  multiplications by ``1 / span`` instead of divisions (exact to about ``1e-14``), a second the
  smallest key (the score's bits, whose order is the order of non-negative doubles, with the
  member's position in the low bits), a third counts the members within ``1e-8`` of it. When that
  is one, the key names the exact argmin; otherwise those members are scored exactly as
  the reference does (``sum((x - lo) / span)`` in criterion order, zero-range criteria skipped)
  and the smallest exact score wins, ties to the earliest entry. ``astar-po-matlab`` takes the
  smallest ``g``.
* **Front** (the front rules; :func:`_front_enter`, :func:`_front_leave`): an open cell off the
  front sits in the list of a front cell that dominated it when checked (circular doubly linked
  lists with one sentinel per cell). An entering cell is checked against the front in one vector
  pass; if nothing dominates it, the front cells it dominates leave with their lists into its
  list. When a front cell leaves, only the cells of its list are re-checked, in lexicographic
  order of their criteria (a cell never dominates one before it), against the front; none of them
  can dominate a front cell (it would be dominated by the leaving cell, so would that front cell).

Cost per expansion (``m`` open cells, ``F`` front cells): ``astar-norm`` ``O(m)`` vector work
(about 0.5 ns per member on this machine); the front rules ``O(F)`` for the selection and ``O(F)``
per entering successor. Memory: about 90 bytes per grid cell, allocated lazily (``np.empty``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.astar import FOUND, NO_PATH, RUNNING, trace_back
from planner.po_reference import MODE_MATLAB, MODE_NORM

#: Criteria columns of the pool (``g, h, e, s``).
NCRIT = 4
#: Members whose approximate score is within this (plus :data:`KEY_ROUNDING`) of the smallest are
#: scored exactly; larger than twice the approximation's error (about 1e-14) plus the key rounding.
SCORE_SLACK = 1e-8
#: Low bits of a score key that hold the member's position (:func:`_min_key`).
INDEX_BITS = 20
_INDEX_MASK = (1 << INDEX_BITS) - 1
#: Largest amount a key rounds a score (in [0, 4]) down: ``2**INDEX_BITS`` ulps of 4.
KEY_ROUNDING = 2.0**INDEX_BITS * 2.0**-50
#: Bits of ``+inf`` as a signed 64-bit integer (the largest key of a non-negative double).
INF_BITS = 0x7FF0000000000000
_SIGN_FLIP = 0x7FFFFFFFFFFFFFFF
#: Fast-math flags that let the scans vectorise without changing what they compute here: no NaN or
#: inf among the criteria, and no re-association (each term keeps its ``(x - lo) * r`` form).
_SAFE_FAST = {"nnan", "ninf", "nsz", "contract"}


@njit(cache=True, inline="always")
def _okey(b: int) -> int:
    """Order-preserving map of a double's bits to a signed integer (an involution)."""
    return b ^ ((b >> 63) & _SIGN_FLIP)


@njit(cache=True, inline="always")
def _column_range(xbits: np.ndarray, c: int, count: int, lohibits: np.ndarray) -> None:
    """Exact min and max of column ``c`` over the ``count`` members into ``lohi[:, c]``: one vector
    pass over the integer keys of the doubles (``xbits``, ``lohibits``: int64 views of x, lohi)."""
    lo = np.int64(INF_BITS)
    hi = -np.int64(INF_BITS)
    for i in range(count):
        kx = _okey(xbits[c, i])
        lo = min(kx, lo)
        hi = max(kx, hi)
    lohibits[0, c] = _okey(lo)
    lohibits[1, c] = _okey(hi)


@njit(cache=True, fastmath=_SAFE_FAST, inline="always")
def _approx_scores(x: np.ndarray, count: int, lohi: np.ndarray, r0: float, r1: float, r2: float,
                   r3: float, buf: np.ndarray) -> None:
    """``buf[i]`` = approximate normalised sum of member ``i`` (exact to about 1e-14): one vector pass."""
    l0, l1, l2, l3 = lohi[0, 0], lohi[0, 1], lohi[0, 2], lohi[0, 3]
    for i in range(count):
        buf[i] = (x[0, i] - l0) * r0 + (x[1, i] - l1) * r1 + (x[2, i] - l2) * r2 + (x[3, i] - l3) * r3


@njit(cache=True, inline="always")
def _min_key(bits: np.ndarray, count: int) -> int:
    """Smallest key ``(bits[i] with the low INDEX_BITS replaced by i)`` of ``count`` non-negative
    doubles (``bits``: their int64 view): one vector pass. Non-negative doubles order as their bits
    do, so the key orders the members by their value rounded down by at most
    :data:`KEY_ROUNDING`, then by position."""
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
def _exact_score(x: np.ndarray, i: int, lohi: np.ndarray) -> float:
    """The reference's score of member ``i``: ``sum((x - lo) / span)`` over the criteria with a span."""
    score = 0.0
    for c in range(NCRIT):
        span = lohi[1, c] - lohi[0, c]
        if span > 0:
            score += (x[c, i] - lohi[0, c]) / span
    return score


@njit(cache=True, inline="always")
def _refresh(xbits: np.ndarray, count: int, lohibits: np.ndarray, dirty: np.ndarray) -> None:
    """Recompute the ranges of the columns whose extreme member left."""
    for c in range(NCRIT):
        if dirty[c]:
            _column_range(xbits, c, count, lohibits)
            dirty[c] = False


@njit(cache=True, inline="always")
def _inverse_span(lohi: np.ndarray, c: int) -> float:
    span = lohi[1, c] - lohi[0, c]
    return 1.0 / span if span > 0 else 0.0


@njit(cache=True, inline="always")
def _select(x: np.ndarray, xbits: np.ndarray, pid: np.ndarray, pord: np.ndarray, count: int,
            lohi: np.ndarray, lohibits: np.ndarray, dirty: np.ndarray, buf: np.ndarray,
            bufbits: np.ndarray, conv: np.ndarray, convbits: np.ndarray, mode: int) -> int:
    """The pool member the rule expands (see the module docstring); returns its cell.

    ``buf`` holds the approximate scores (pool-sized); ``conv`` is one double and ``convbits`` its
    int64 view. Every ``*bits`` array is the int64 view of its namesake, made once by the caller
    (a view made here would cost two atomic reference-count updates per call).
    """
    if count == 1:
        return pid[0]
    if mode == MODE_MATLAB:  # the smallest g, ties to the earliest entry
        best = 0
        for i in range(1, count):
            if x[0, i] < x[0, best] or (x[0, i] == x[0, best] and pord[i] < pord[best]):
                best = i
        return pid[best]
    _refresh(xbits, count, lohibits, dirty)
    _approx_scores(x, count, lohi, _inverse_span(lohi, 0), _inverse_span(lohi, 1), _inverse_span(lohi, 2),
                   _inverse_span(lohi, 3), buf)
    k1 = _min_key(bufbits, count)
    convbits[0] = k1 & ~_INDEX_MASK
    limit = conv[0] + KEY_ROUNDING + SCORE_SLACK  # every score that can be the smallest is below
    if count <= _INDEX_MASK + 1 and _count_at_most(buf, count, limit) == 1:
        return pid[k1 & _INDEX_MASK]  # the only member near the smallest score: the exact argmin
    best = -1
    best_score = np.inf
    for i in range(count):
        if buf[i] <= limit:
            s = _exact_score(x, i, lohi)
            if s < best_score or (s == best_score and pord[i] < pord[best]):
                best = i
                best_score = s
    return pid[best]


@njit(cache=True, inline="always")
def _pool_add(v: int, cn: np.ndarray, order_of: np.ndarray, x: np.ndarray, pid: np.ndarray,
              pord: np.ndarray, pos: np.ndarray, count: int, lohi: np.ndarray, dirty: np.ndarray) -> int:
    """Append cell ``v`` to the pool; returns the new count."""
    for c in range(NCRIT):
        val = cn[v, c]
        x[c, count] = val
        if not dirty[c]:
            if val < lohi[0, c] or count == 0:
                lohi[0, c] = val
            if val > lohi[1, c] or count == 0:
                lohi[1, c] = val
    pid[count] = v
    pord[count] = order_of[v]
    pos[v] = count
    return count + 1


@njit(cache=True, inline="always")
def _pool_remove(v: int, x: np.ndarray, pid: np.ndarray, pord: np.ndarray, pos: np.ndarray,
                 count: int, lohi: np.ndarray, dirty: np.ndarray) -> int:
    """Remove cell ``v`` from the pool (the last member fills its place); returns the new count."""
    p = pos[v]
    for c in range(NCRIT):
        val = x[c, p]
        if val == lohi[0, c] or val == lohi[1, c]:
            dirty[c] = True
    last = count - 1
    if p != last:
        for c in range(NCRIT):
            x[c, p] = x[c, last]
        w = pid[last]
        pid[p] = w
        pord[p] = pord[last]
        pos[w] = p
    pos[v] = -1
    return last


@njit(cache=True, fastmath=_SAFE_FAST, inline="always")
def _probe(x: np.ndarray, count: int, a0: float, a1: float, a2: float, a3: float,
           down: bool) -> tuple[int, int]:
    """One vector pass comparing the vector ``a`` with every member: ``(w, d)`` with ``w`` the
    position of a member that dominates ``a`` (the last one; -1 if none) and ``d`` the number of
    members ``a`` dominates (counted only with ``down``).

    Dominance (weakly better everywhere, strictly somewhere) from the signs of the differences
    ``x - a``: ``fl(x - a)`` has the sign of ``x - a`` for finite doubles, so a member dominates
    ``a`` when the largest difference is ``<= 0`` and the smallest ``< 0``, and ``a`` dominates it
    when the smallest is ``>= 0`` and the largest ``> 0``.
    """
    best = np.int64(0)
    d = np.int64(0)
    for i in range(count):
        d0 = x[0, i] - a0
        d1 = x[1, i] - a1
        d2 = x[2, i] - a2
        d3 = x[3, i] - a3
        hi = max(max(d0, d1), max(d2, d3))
        lo = min(min(d0, d1), min(d2, d3))
        best = max(best, (i + 1) * (np.int64(hi <= 0.0) & np.int64(lo < 0.0)))
        if down:
            d += np.int64(lo >= 0.0) & np.int64(hi > 0.0)
    return best - 1, d


@njit(cache=True, inline="always")
def _dominated_member(x: np.ndarray, i: int, a0: float, a1: float, a2: float, a3: float) -> bool:
    """Whether the vector ``a`` dominates member ``i``."""
    le = (a0 <= x[0, i]) & (a1 <= x[1, i]) & (a2 <= x[2, i]) & (a3 <= x[3, i])
    lt = (a0 < x[0, i]) | (a1 < x[1, i]) | (a2 < x[2, i]) | (a3 < x[3, i])
    return le & lt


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
def _front_enter(v: int, cn: np.ndarray, order_of: np.ndarray, x: np.ndarray, pid: np.ndarray,
                 pord: np.ndarray, pos: np.ndarray, count: int, lohi: np.ndarray, dirty: np.ndarray,
                 nxt: np.ndarray, prv: np.ndarray, n: int) -> int:
    """Open cell ``v`` (criteria in ``cn[v]``) joins the front or the list of a front cell that
    dominates it; returns the new front size."""
    a0, a1, a2, a3 = cn[v, 0], cn[v, 1], cn[v, 2], cn[v, 3]
    w, d = _probe(x, count, a0, a1, a2, a3, True)
    if w >= 0:
        _link_after(nxt, prv, n + pid[w], v)
        pos[v] = -1
        return count
    head = n + v
    nxt[head] = head
    prv[head] = head
    i = count - 1 if d > 0 else -1
    while i >= 0:  # descending: the member moved into a hole is one already looked at
        if _dominated_member(x, i, a0, a1, a2, a3):
            f = pid[i]
            count = _pool_remove(f, x, pid, pord, pos, count, lohi, dirty)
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
        i -= 1
    return _pool_add(v, cn, order_of, x, pid, pord, pos, count, lohi, dirty)


@njit(cache=True, inline="always")
def _lex_less(cn: np.ndarray, a: int, b: int) -> bool:
    for c in range(NCRIT):
        if cn[a, c] != cn[b, c]:
            return cn[a, c] < cn[b, c]
    return False


@njit(cache=True, inline="always")
def _front_leave(v: int, cn: np.ndarray, order_of: np.ndarray, x: np.ndarray, pid: np.ndarray,
                 pord: np.ndarray, pos: np.ndarray, count: int, lohi: np.ndarray, dirty: np.ndarray,
                 nxt: np.ndarray, prv: np.ndarray, n: int, tmp: np.ndarray) -> int:
    """Open cell ``v`` leaves the structure; the cells it held in its list are re-checked."""
    if pos[v] < 0:
        _unlink(nxt, prv, v)
        return count
    count = _pool_remove(v, x, pid, pord, pos, count, lohi, dirty)
    head = n + v
    nc = 0
    y = nxt[head]
    while y != head:
        tmp[nc] = y
        nc += 1
        y = nxt[y]
    nxt[head] = head
    prv[head] = head
    for i in range(1, nc):  # insertion sort, lexicographic (lists are short)
        z = tmp[i]
        j = i - 1
        while j >= 0 and _lex_less(cn, z, tmp[j]):
            tmp[j + 1] = tmp[j]
            j -= 1
        tmp[j + 1] = z
    for i in range(nc):
        z = tmp[i]
        a0, a1, a2, a3 = cn[z, 0], cn[z, 1], cn[z, 2], cn[z, 3]
        w = _probe(x, count, a0, a1, a2, a3, False)[0]
        if w >= 0:
            _link_after(nxt, prv, n + pid[w], z)
            pos[z] = -1
        else:
            zh = n + z
            nxt[zh] = zh
            prv[zh] = zh
            count = _pool_add(z, cn, order_of, x, pid, pord, pos, count, lohi, dirty)
    return count


@njit(cache=True, _nrt=False)  # no reference counting: see the docstring
def flat_slice(
    succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray, s_in: np.ndarray,
    use_solar: bool, goal: int, mode: int, g: np.ndarray, parent: np.ndarray, state: np.ndarray,
    order_of: np.ndarray, cn: np.ndarray, pos: np.ndarray, nxt: np.ndarray, prv: np.ndarray,
    x: np.ndarray, pid: np.ndarray, pord: np.ndarray, lohi: np.ndarray, dirty: np.ndarray,
    buf: np.ndarray, tmp: np.ndarray, xbits: np.ndarray, lohibits: np.ndarray, bufbits: np.ndarray,
    conv: np.ndarray, convbits: np.ndarray, ints: np.ndarray, budget: int,
) -> int:
    """At most ``budget`` expansions of Alg. 1 (see :mod:`planner.astar_po`); returns a status.

    ``ints = [open count, entry counter, expansions, pool count]``; the pool is the open list
    (``astar-norm``) or its front; ``*bits`` are int64 views of their namesakes (``conv``: one
    double). Compiled without numba's reference counting (``_nrt=False``; it allocates nothing): with
    it, every inlined helper that takes arrays cost a few atomic increments and decrements, about
    two thirds of the run time.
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
        q = _select(x, xbits, pid, pord, count, lohi, lohibits, dirty, buf, bufbits, conv, convbits, mode)
        if keep_front:
            count = _front_leave(q, cn, order_of, x, pid, pord, pos, count, lohi, dirty, nxt, prv, n, tmp)
        else:
            count = _pool_remove(q, x, pid, pord, pos, count, lohi, dirty)
        state[q] = 2
        m -= 1
        expansions += 1
        budget -= 1
        found = False
        gq = g[q]
        for d in range(8):
            j = succ[q, d]
            if j < 0:
                continue
            if j == goal:
                parent[j] = q
                found = True
                break
            ng = gq + step[d]
            sj = state[j]
            if sj != 0 and g[j] <= ng:
                continue  # lines 13-14: same cell open/closed with a cost no larger
            if sj == 1:
                if keep_front:
                    count = _front_leave(j, cn, order_of, x, pid, pord, pos, count, lohi, dirty, nxt, prv, n,
                                         tmp)
                else:
                    count = _pool_remove(j, x, pid, pord, pos, count, lohi, dirty)
            else:  # new, or closed and reopened (line 15)
                counter += 1
                order_of[j] = counter
                state[j] = 1
                m += 1
            g[j] = ng
            parent[j] = q
            cn[j, 0] = ng
            cn[j, 1] = h[j]
            cn[j, 2] = e[j]
            cn[j, 3] = s_in[q, d] if use_solar else 0.0
            if keep_front:
                count = _front_enter(j, cn, order_of, x, pid, pord, pos, count, lohi, dirty, nxt, prv, n)
            else:
                count = _pool_add(j, cn, order_of, x, pid, pord, pos, count, lohi, dirty)
        if found:
            status = FOUND
            break
    ints[0] = m
    ints[1] = counter
    ints[2] = expansions
    ints[3] = count
    return status


class FlatSearch:
    """State of one run of Alg. 1 on the flat kernel, advanced in bounded slices.

    Parameters
    ----------
    succ, step, h, e, s_in, use_solar, start, goal, mode
        As for :func:`planner.po_reference.reference_kernel`.
    """

    def __init__(self, succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray,
                 s_in: np.ndarray, use_solar: bool, start: int, goal: int, mode: int) -> None:
        n = succ.shape[0]
        self.static = (np.ascontiguousarray(succ), np.ascontiguousarray(step, dtype=np.float64),
                       np.ascontiguousarray(h, dtype=np.float64), np.ascontiguousarray(e, dtype=np.float64),
                       np.ascontiguousarray(s_in, dtype=np.float64), bool(use_solar), int(goal), int(mode))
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
        self.lohi = np.zeros((2, NCRIT))
        self.dirty = np.zeros(NCRIT, np.bool_)
        self.buf = np.empty(n)
        self.tmp = np.empty(n if keep_front else 1, np.int64)
        self.conv = np.empty(1)
        self.bits = (self.x.view(np.int64), self.lohi.view(np.int64), self.buf.view(np.int64),
                     self.conv.view(np.int64))
        self.ints = np.zeros(4, np.int64)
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
                                 self.lohi, self.dirty)
        self.ints[0] = 1

    @property
    def expansions(self) -> int:
        """Expansions so far."""
        return int(self.ints[2])

    def advance(self, budget: int) -> tuple[bool, int]:
        """At most ``budget`` expansions; returns ``(finished, expansions so far)``."""
        if self.status == RUNNING:
            self.status = flat_slice(
                *self.static, self.g, self.parent, self.state, self.order_of, self.cn, self.pos, self.nxt,
                self.prv, self.x, self.pid, self.pord, self.lohi, self.dirty, self.buf, self.tmp, *self.bits[:3],
                self.conv, self.bits[3], self.ints, int(budget))
        return self.status != RUNNING, self.expansions

    def path(self) -> np.ndarray:
        """Flat path of a finished search (empty when the goal is unreachable)."""
        if self.status != FOUND:
            return np.empty(0, np.int64)
        if self.start == self.goal:
            return np.array([self.start], np.int64)
        return trace_back(self.parent, self.start, self.goal)


def flat_kernel(succ: np.ndarray, step: np.ndarray, h: np.ndarray, e: np.ndarray, s_in: np.ndarray,
                use_solar: bool, start: int, goal: int, mode: int) -> tuple[np.ndarray, int]:
    """Alg. 1 with the chosen selection rule on the flat kernel, run to the end; returns
    ``(flat path, expansions)``, the same as :func:`planner.po_reference.reference_kernel`."""
    run = FlatSearch(succ, step, h, e, s_in, use_solar, start, goal, mode)
    while not run.advance(1 << 40)[0]:
        pass
    return run.path(), run.expansions
