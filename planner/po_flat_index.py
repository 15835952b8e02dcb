"""A score index over the flat kernel's pool (:mod:`planner.po_flat_pool`): members bucketed by one
criterion, each bucket a binary heap on the weighted sum of the other criteria.

The paper's normalised sum of a member is ``sum_c (x_c - lo_c) * r_c`` with ``r_c = 1 / span_c``
over the pool's ranges. On large maps the ranges of all criteria but one stay put for hundreds of
expansions (on the 1000x1000 goal map of ``benchmarks/bench_scale.py``, only the minimum of ``e``
moves, at 16-45 % of the expansions; the other seven ends change at under 1 %). With the other
ranges fixed, a member's sum splits into a fixed key ``A = sum_{c != b} (x_c - lo_c) * r_c``, known at
entry, and the moving term ``(x_b - lo_b) * r_b`` of the one criterion ``b``. The index keeps the
members in buckets of ``x_b`` (equal widths over ``x_b``'s range when built), each bucket a min-heap
on ``A``; a bucket's sums are at least its heap's root plus the term of the smallest ``x_b`` it
ever held, so a branch and bound over the buckets (best bound first, then every bucket whose bound
does not exceed the best sum found) visits only the heap nodes whose sum can be within the slack of
the smallest, and collects them as candidates for the exact re-scoring of
:func:`planner.po_flat_pool._select`.

The index is valid while the ranges of the criteria other than ``b`` equal those it was built with;
the pool stops using it when they move (or a bucket fills), and rebuilds it once they have stayed
put for :data:`QUIET` selections (the criterion ``b`` is then the one whose range moved last).
Per expansion, with ``m`` members in ``k`` buckets: ``O(k)`` for the bounds (one contiguous pass),
``O(log(m / k))`` per entry or removal, and the visited heap nodes (about the members within one
bucket's width of the smallest sum, plus their children); a rebuild costs ``O(m)``.

Arrays (``ix`` is the tuple ``(hf, hn, bk, bf, ixi, ixf, work)``; ``n`` slots, ``B`` buckets at most):

* ``hf`` (2, n) float: per slot, the key ``A`` and the member's ``x_b``;
* ``hn`` (3, n) int: ``hn[0, slot]`` the cell in a slot; ``hn[1, cell]`` its slot, ``hn[2, cell]``
  its bucket;
* ``bk`` (3, B) int: per bucket, first slot, members, capacity (buckets are contiguous runs of
  slots, capacities sum to at most ``n``);
* ``bf`` (3, B) float: per bucket, the smallest ``x_b`` it held since the build, its heap's root
  key (``inf`` when empty), and scratch for the bounds;
* ``ixi``, ``ixf``: the scalars below; ``work`` (2, n) int: the search stack and the candidates.
"""

from __future__ import annotations

import numpy as np
from numba import njit

NCRIT = 4
#: Most buckets; the build uses about one per :data:`PER_BUCKET` members, at least :data:`MIN_BUCKETS`.
MAX_BUCKETS = 4096
MIN_BUCKETS = 16
PER_BUCKET = 4
#: Buckets cover the criterion's range when built widened by this share of its span on each side
#: (the range drifts: values beyond go to the end buckets, whose crowding triggers a rebuild).
MARGIN = 0.5
#: Pool size from which the index is built, and the selections the other ranges must stay put first.
MIN_COUNT = 384
QUIET = 8
#: ``ixi`` slots: validity, the bucketed criterion, buckets in use, the two thresholds above,
#: members per bucket, builds so far, then per criterion the selections since its range moved.
VALID, CRIT, NBUCKETS, MINCOUNT, QUIETK, PERBUCKET, BUILDS, LEAVES, QUIET0 = 0, 1, 2, 3, 4, 5, 6, 7, 8
IXI_LEN = QUIET0 + NCRIT
#: ``ixf`` slots: the ranges and inverse spans built with, the bucket origin and inverse width, and
#: the ranges at the previous selection.
LO, HI, R, ORIGIN, INVW, PLO, PHI = 0, 4, 8, 12, 13, 14, 18
IXF_LEN = PHI + NCRIT


def new_index(n: int, min_count: int = MIN_COUNT, quiet: int = QUIET, per_bucket: int = PER_BUCKET) -> tuple:
    """Arrays of an empty (invalid) index over at most ``n`` members.

    Parameters
    ----------
    n
        Slots: the most members the pool can hold (the grid's cells).
    min_count, quiet, per_bucket
        Pool size from which the index is built, selections the other ranges must stay put before,
        and members per bucket at a build (tests use small values to exercise the index on small pools).
    """
    ixi = np.zeros(IXI_LEN, np.int64)
    ixi[MINCOUNT], ixi[QUIETK], ixi[PERBUCKET] = max(int(min_count), 2), max(int(quiet), 0), max(int(per_bucket), 1)
    ixf = np.zeros(IXF_LEN)
    ixf[PLO:] = np.nan  # no previous selection: every range counts as just moved
    return (np.empty((2, n)), np.empty((3, n), np.int64), np.zeros((4, MAX_BUCKETS), np.int64),
            np.zeros((2, 2 * MAX_BUCKETS)), ixi, ixf, np.empty((2, n), np.int64))


@njit(cache=True, inline="always")
def _bound(bf: np.ndarray, i: int, lo_b: float, r_b: float) -> float:
    """Lower bound of the sums under tree node ``i`` (``nan`` or ``inf`` when it holds no member)."""
    return bf[1, i] + (max(bf[0, i], lo_b) - lo_b) * r_b


@njit(cache=True, inline="always")
def _tree_up(bf: np.ndarray, i: int) -> None:
    """Recompute the minima on the path from leaf ``i``'s parent to the root."""
    i >>= 1
    while i >= 1:
        bf[0, i] = min(bf[0, 2 * i], bf[0, 2 * i + 1])
        bf[1, i] = min(bf[1, 2 * i], bf[1, 2 * i + 1])
        i >>= 1


@njit(cache=True, inline="always")
def _bucket_of(v: float, ixf: np.ndarray, nb: int) -> int:
    t = (v - ixf[ORIGIN]) * ixf[INVW]
    t = min(max(t, 0.0), nb - 1.0)  # clamped: values outside the range built with go to the ends
    return int(t)


@njit(cache=True, inline="always")
def _key(cn: np.ndarray, v: int, b: int, ixf: np.ndarray) -> float:
    """``A`` of the criteria ``cn[v]`` (the weighted sum without criterion ``b``)."""
    s = 0.0
    for c in range(NCRIT):
        if c != b:
            s += (cn[v, c] - ixf[LO + c]) * ixf[R + c]
    return s


@njit(cache=True, inline="always")
def _swap(hf: np.ndarray, hn: np.ndarray, s: int, t: int) -> None:
    k, v, cs = hf[0, s], hf[1, s], hn[0, s]
    hf[0, s], hf[1, s], hn[0, s] = hf[0, t], hf[1, t], hn[0, t]
    hf[0, t], hf[1, t], hn[0, t] = k, v, cs
    hn[1, hn[0, s]] = s
    hn[1, cs] = t


@njit(cache=True, inline="always")
def _sift_up(hf: np.ndarray, hn: np.ndarray, st: int, i: int) -> int:
    while i > 0:
        p = (i - 1) >> 1
        if hf[0, st + p] <= hf[0, st + i]:
            break
        _swap(hf, hn, st + p, st + i)
        i = p
    return i


@njit(cache=True, inline="always")
def _sift_down(hf: np.ndarray, hn: np.ndarray, st: int, cnt: int, i: int) -> None:
    while True:
        c = 2 * i + 1
        if c >= cnt:
            break
        if c + 1 < cnt and hf[0, st + c + 1] < hf[0, st + c]:
            c += 1
        if hf[0, st + i] <= hf[0, st + c]:
            break
        _swap(hf, hn, st + i, st + c)
        i = c


@njit(cache=True, inline="always")
def ix_insert(v: int, cn: np.ndarray, ix: tuple) -> None:
    """Member cell ``v`` with criteria ``cn[v]`` enters the index (if valid; a full bucket invalidates it)."""
    hf, hn, bk, bf, ixi, ixf, _ = ix
    if ixi[VALID] == 0:
        return
    b = ixi[CRIT]
    xb = cn[v, b]
    k = _bucket_of(xb, ixf, ixi[NBUCKETS])
    cnt = bk[1, k]
    if cnt == bk[2, k] or ((k == 0 or k == ixi[NBUCKETS] - 1) and cnt >= 4 * ixi[PERBUCKET] + 4):
        ixi[VALID] = 0  # full, or the range drifted past the margin: rebuilt at a next selection
        return
    st = bk[0, k]
    s = st + cnt
    hf[0, s] = _key(cn, v, b, ixf)
    hf[1, s] = xb
    hn[0, s] = v
    hn[1, v] = s
    hn[2, v] = k
    bk[1, k] = cnt + 1
    if _sift_up(hf, hn, st, cnt) == 0 or xb < bf[0, ixi[LEAVES] + k]:
        leaf = ixi[LEAVES] + k
        bf[0, leaf] = min(bf[0, leaf], xb)
        bf[1, leaf] = hf[0, st]
        _tree_up(bf, leaf)


@njit(cache=True, inline="always")
def ix_remove(v: int, ix: tuple) -> None:
    """Member cell ``v`` leaves the index (if valid)."""
    hf, hn, bk, bf, ixi, _, _ = ix
    if ixi[VALID] == 0:
        return
    k = hn[2, v]
    st = bk[0, k]
    cnt = bk[1, k] - 1
    bk[1, k] = cnt
    i = hn[1, v] - st
    if i != cnt:
        _swap(hf, hn, st + i, st + cnt)  # the last member fills the hole, then finds its place
        if _sift_up(hf, hn, st, i) == i:
            _sift_down(hf, hn, st, cnt, i)
    root = hf[0, st] if cnt > 0 else np.inf
    leaf = ixi[LEAVES] + k
    if root != bf[1, leaf]:
        bf[1, leaf] = root
        _tree_up(bf, leaf)


@njit(cache=True, inline="always")
def ix_build(x: np.ndarray, pid: np.ndarray, count: int, lohi: np.ndarray, r0: float, r1: float, r2: float,
             r3: float, b: int, ix: tuple) -> None:
    """Build the index over the ``count`` pool members, bucketing criterion ``b``, with the current
    ranges ``lohi`` and inverse spans ``r0 .. r3``."""
    hf, hn, bk, bf, ixi, ixf, _ = ix
    n = hf.shape[1]
    for c in range(NCRIT):
        ixf[LO + c] = lohi[0, c]
        ixf[HI + c] = lohi[1, c]
    ixf[R], ixf[R + 1], ixf[R + 2], ixf[R + 3] = r0, r1, r2, r3
    nb = min(max(count // ixi[PERBUCKET], MIN_BUCKETS), MAX_BUCKETS, max(n // 2, 1))
    span = lohi[1, b] - lohi[0, b]
    invw = nb / (span * (1.0 + 2.0 * MARGIN)) if span > 0 else 0.0
    ixf[ORIGIN] = lohi[0, b] - MARGIN * span
    ixf[INVW] = invw if invw < np.inf else 0.0
    ixi[CRIT] = b
    ixi[NBUCKETS] = nb
    leaves = 1
    while leaves < nb:
        leaves *= 2
    ixi[LEAVES] = leaves
    for i in range(2 * leaves):
        bf[0, i] = np.inf
        bf[1, i] = np.inf
    for k in range(nb):
        bk[1, k] = 0
    for i in range(count):
        k = _bucket_of(x[b, i], ixf, nb)
        hn[2, pid[i]] = k
        bk[1, k] += 1
    extra = (n - count) // nb
    st = 0
    for k in range(nb):
        bk[0, k] = st
        bk[2, k] = bk[1, k] + extra
        st += bk[2, k]
        bk[1, k] = 0
    for i in range(count):
        v = pid[i]
        k = hn[2, v]
        s = bk[0, k] + bk[1, k]
        bk[1, k] += 1
        key = 0.0
        for c in range(NCRIT):
            if c != b:
                key += (x[c, i] - ixf[LO + c]) * ixf[R + c]
        hf[0, s] = key
        hf[1, s] = x[b, i]
        hn[0, s] = v
        hn[1, v] = s
        bf[0, leaves + k] = min(bf[0, leaves + k], x[b, i])
    for k in range(nb):  # Floyd's heap construction per bucket
        cnt = bk[1, k]
        for i in range((cnt >> 1) - 1, -1, -1):
            _sift_down(hf, hn, bk[0, k], cnt, i)
        if cnt > 0:
            bf[1, leaves + k] = hf[0, bk[0, k]]
    for i in range(leaves - 1, 0, -1):
        bf[0, i] = min(bf[0, 2 * i], bf[0, 2 * i + 1])
        bf[1, i] = min(bf[1, 2 * i], bf[1, 2 * i + 1])
    ixi[VALID] = 1
    ixi[BUILDS] += 1


@njit(cache=True, inline="always")
def ix_range(b: int, lohi: np.ndarray, ix: tuple) -> None:
    """Exact min and max of criterion ``b`` over the members, and how many attain each, into
    ``lohi[:, b]``, from the lowest and the highest non-empty buckets only (bucketing is monotone in
    ``x_b``, so they hold the extremes)."""
    hf, _, bk, _, ixi, _, _ = ix
    nb = ixi[NBUCKETS]
    k = 0
    while k < nb and bk[1, k] == 0:
        k += 1
    if k == nb:
        return
    lo = np.inf
    nlo = 0.0
    for s in range(bk[0, k], bk[0, k] + bk[1, k]):
        v = hf[1, s]
        if v < lo:
            lo = v
            nlo = 1.0
        elif v == lo:
            nlo += 1.0
    k = nb - 1
    while bk[1, k] == 0:
        k -= 1
    hi = -np.inf
    nhi = 0.0
    for s in range(bk[0, k], bk[0, k] + bk[1, k]):
        v = hf[1, s]
        if v > hi:
            hi = v
            nhi = 1.0
        elif v == hi:
            nhi += 1.0
    lohi[0, b] = lo
    lohi[1, b] = hi
    lohi[2, b] = nlo
    lohi[3, b] = nhi


@njit(cache=True, inline="always")
def _explore(k: int, lo_b: float, r_b: float, slack: float, best: float, ncand: int, ix: tuple,
             buf: np.ndarray) -> tuple[int, float]:
    """Visit bucket ``k``'s heap nodes whose sum can be within ``slack`` of the best so far; append
    the slots of those that are to ``work[1]`` and their sums to ``buf``."""
    hf, _, bk, bf, ixi, _, work = ix
    st = bk[0, k]
    cnt = bk[1, k]
    if cnt == 0:
        return ncand, best
    leaf = ixi[LEAVES] + k
    edge = (max(bf[0, leaf], lo_b) - lo_b) * r_b
    top = 0
    work[0, 0] = 0
    while top >= 0:
        i = work[0, top]
        top -= 1
        s = st + i
        if hf[0, s] + edge > best + slack:
            continue
        sc = hf[0, s] + (hf[1, s] - lo_b) * r_b
        if sc <= best + slack:
            work[1, ncand] = s
            buf[ncand] = sc
            ncand += 1
            best = min(best, sc)
        c = 2 * i + 1
        if c < cnt:
            top += 1
            work[0, top] = c
            if c + 1 < cnt:
                top += 1
                work[0, top] = c + 1
    return ncand, best


@njit(cache=True, inline="always")
def ix_candidates(lo_b: float, r_b: float, slack: float, ix: tuple, buf: np.ndarray) -> tuple[int, float]:
    """Branch and bound over the tree of buckets (the child with the smaller bound first, nodes
    whose bound exceeds the best sum found plus ``slack`` cut): ``(candidates, smallest approximate
    sum)``; the candidates' slots are in ``work[1]`` and their sums in ``buf`` (a superset of the
    members within ``slack`` of the smallest, which the caller filters)."""
    _, _, bk, bf, ixi, _, _ = ix
    leaves = ixi[LEAVES]
    stack = bk[3]
    best = np.inf
    ncand = 0
    top = 0
    stack[0] = 1
    while top >= 0:
        i = stack[top]
        top -= 1
        if not _bound(bf, i, lo_b, r_b) <= best + slack:  # also cuts empty nodes (inf or nan)
            continue
        if i >= leaves:
            ncand, best = _explore(i - leaves, lo_b, r_b, slack, best, ncand, ix, buf)
            continue
        a, c = 2 * i, 2 * i + 1
        if _bound(bf, c, lo_b, r_b) < _bound(bf, a, lo_b, r_b):
            a, c = c, a
        stack[top + 1] = c
        stack[top + 2] = a  # the better child on top
        top += 2
    return ncand, best


@njit(cache=True, inline="always")
def ix_ready(x: np.ndarray, pid: np.ndarray, count: int, lohi: np.ndarray, r0: float, r1: float, r2: float,
             r3: float, ix: tuple) -> bool:
    """At a selection, with exact ranges ``lohi``: count the selections each range has stayed put,
    drop the index if a range other than its criterion's moved, build it if the pool is large and
    all ranges but one have been quiet long enough; returns whether the index can select."""
    _, _, _, _, ixi, ixf, _ = ix
    for c in range(NCRIT):
        if lohi[0, c] != ixf[PLO + c] or lohi[1, c] != ixf[PHI + c]:
            ixi[QUIET0 + c] = 0
        else:
            ixi[QUIET0 + c] += 1
        ixf[PLO + c] = lohi[0, c]
        ixf[PHI + c] = lohi[1, c]
    if ixi[VALID] != 0:
        b = ixi[CRIT]
        for c in range(NCRIT):
            if c != b and (lohi[0, c] != ixf[LO + c] or lohi[1, c] != ixf[HI + c]):
                ixi[VALID] = 0
        if ixi[VALID] != 0:
            return True
    if count < ixi[MINCOUNT]:
        return False
    b = 0
    for c in range(1, NCRIT):
        if ixi[QUIET0 + c] < ixi[QUIET0 + b]:
            b = c
    for c in range(NCRIT):
        if c != b and ixi[QUIET0 + c] < ixi[QUIETK]:
            return False
    ix_build(x, pid, count, lohi, r0, r1, r2, r3, b, ix)
    return True
