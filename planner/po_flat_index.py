"""A score index over the flat kernel's pool (:mod:`planner.po_flat_pool`): members bucketed by one
criterion, each bucket a binary heap on the member's normalised sum with the ranges of the last build.

The paper's normalised sum of a member is ``sum_c (x_c - lo_c) * r_c`` with ``r_c = 1 / span_c``
over the pool's ranges. On large maps the ranges of all criteria but one barely move (on the
1000x1000 goal map of ``benchmarks/bench_scale.py``, only the minimum of ``e`` moves often, at
16-45 % of the expansions; the other seven ends at under 1 %: ``benchmarks/bench_score_index.py
--ranges``). A member's key ``K = sum_c (x_c - lo0_c) * r0_c`` is made at entry with the ranges of
the last build (``lo0``, ``r0``). Its sum today differs from ``K`` by a term per criterion, linear
in ``x_c``: for the criteria other than one, ``b``, the terms' spread over today's ranges is
bounded for all members at once (:func:`ix_ready`); the term of ``b``,
``(x_b - lo0_b) * (r_b - r0_b) - (lo_b - lo0_b) * r_b``, is bounded per node of the index from the
node's smallest and largest ``x_b`` (:func:`query_terms`), so the bounds stay tight while
``b``'s range moves. The index keeps the members in buckets of ``x_b`` (equal widths over ``x_b``'s
range when built, widened by :data:`MARGIN`), each bucket a min-heap on ``K``, and a complete
binary tree over the buckets of the smallest key and the smallest and largest ``x_b`` under each
node: a lower bound of every sum beneath. A branch and bound down the tree (the better child
first) and into the heaps (:mod:`planner.po_flat_index_query`) visits only the nodes whose sum
can be within the slack of the smallest, and hands them to
:func:`planner.po_flat_pool._select`, which scores them afresh and exactly as the vector pass
would: the same choice, bit for bit.

The index is built once the pool holds :data:`MIN_COUNT` members, and rebuilt when the other
criteria's error spread passes :data:`DRIFT`, a bucket at either end crowds (``x_b``'s range moved
past the margin) or the slots run out. Per expansion, with ``m`` members in ``k`` buckets:
``O(log k + log(m / k))`` per entry or removal, and the visited tree and heap nodes per selection
(the buckets whose sums come within the slack of the smallest, times the tree's depth, and their
members that near); a rebuild costs ``O(m + k)``.

Arrays (``ix`` is the tuple ``(hf, hn, bk, bf, ixi, ixf, work, qf, qx, qi)``; ``n`` slots, ``B`` buckets at most):

* ``hf`` (n, 2) float: per slot, the key ``K`` and the member's ``x_b`` (side by side: one cache line);
* ``hn`` (3, n) int: ``hn[0, slot]`` the pool position of the member in a slot; ``hn[1, p]`` the
  slot of the member at pool position ``p``, ``hn[2, p]`` its bucket (all indexed by compact
  positions, never by cells: a build touches no map-sized array);
* ``bk`` (4, B) int: per bucket, first slot, members, capacity (buckets are contiguous runs of
  slots, packed at a build with room for half as many again; a full bucket moves to the end of the
  slots in use with twice the room, and when none is left the index is rebuilt); the last row is
  the search stack of :func:`planner.po_flat_index_query.ix_candidates`;
* ``bf`` (2B, 4) float: a complete binary tree over the buckets (leaves from ``ixi[LEAVES]``): at a
  leaf, the smallest ``x_b`` the bucket held since the build, its heap's root key (``inf`` when
  empty) and the largest ``x_b`` since the build, both ``x_b`` less ``x_b``'s minimum at the build
  (so a node's bound is a key plus one product: :func:`node_key`); at a node, the minima and the
  maximum of its children's (the fourth column pads a node to 32 bytes: two siblings share a
  cache line);
* ``ixi``, ``ixf``: the scalars below; ``work`` (2, n) int: the search stack and the candidates;
* ``qf``, ``qx``, ``qi``: the queue of next choices (:mod:`planner.po_flat_queue`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.po_flat_queue import QCAP, SCAN_FROM, SCAN_WINDOW, WINDOW, new_queue

NCRIT = 4
#: Most buckets; the build uses about one per :data:`PER_BUCKET` members, at least :data:`MIN_BUCKETS`.
MAX_BUCKETS = 4096
MIN_BUCKETS = 16
PER_BUCKET = 4
#: Buckets cover the criterion's range when built widened by this share of its span on each side
#: (the range drifts: values beyond go to the end buckets, whose crowding triggers a rebuild).
MARGIN = 0.5
#: Pool size from which the index is built.
MIN_COUNT = 1024
#: Largest spread of the keys' error (see :func:`ix_ready`) before a rebuild, in units of the sum.
DRIFT = 2e-4
#: Decay of the per-criterion rate of range changes that picks the bucketed criterion at a build.
DECAY = 0.95
#: ``ixi`` slots: validity, the bucketed criterion, buckets in use, the pool size above, members
#: per bucket, builds so far, the tree's first leaf, slots in use.
VALID, CRIT, NBUCKETS, MINCOUNT, PERBUCKET, BUILDS, LEAVES, USED = 0, 1, 2, 3, 4, 5, 6, 7
IXI_LEN = 8
#: ``ixf`` slots: the minima and inverse spans the keys were made with, the bucket origin and
#: inverse width, the ranges at the previous selection, the rates of change, the keys' error
#: bounds at this selection, the drift allowed, then the bounds of the nodes the branch and bound
#: (:func:`planner.po_flat_index_query.ix_candidates`) puts aside (at most one per tree level).
LO, R, ORIGIN, INVW, PLO, PHI, RATE, SHIFT_LO, SHIFT_HI, DRIFTV, STACK = 0, 4, 8, 9, 10, 14, 18, 22, 23, 24, 25
IXF_LEN = STACK + 64


def new_index(n: int, min_count: int = MIN_COUNT, drift: float = DRIFT, per_bucket: int = PER_BUCKET,
              window: float = WINDOW, queue_from: int = SCAN_FROM, scan_window: float = SCAN_WINDOW,
              queue_cap: int = QCAP) -> tuple:
    """Arrays of an empty (invalid) index over at most ``n`` members.

    Parameters
    ----------
    n
        Slots: the most members the pool can hold (the grid's cells).
    min_count, drift, per_bucket
        Pool size from which the index is built, error spread of the keys allowed before a rebuild,
        and members per bucket at a build (tests use small and extreme values to exercise the
        index on small pools).
    window, queue_from, scan_window, queue_cap
        Window of the queue of next choices (:mod:`planner.po_flat_queue`; 0: none), the pool size
        from which the selection's vector pass fills it too (the index's selections always do), the
        window of those fills, and the most entries it keeps.
    """
    ixi = np.zeros(IXI_LEN, np.int64)
    ixi[MINCOUNT], ixi[PERBUCKET] = max(int(min_count), 2), max(int(per_bucket), 1)
    ixf = np.zeros(IXF_LEN)
    ixf[PLO:RATE] = np.nan  # no previous selection: every range counts as just moved
    ixf[DRIFTV] = max(float(drift), 0.0)
    return (np.empty((n, 2)), np.empty((3, n), np.int64), np.zeros((4, MAX_BUCKETS), np.int64),
            _line_aligned_zeros(2 * MAX_BUCKETS, 4), ixi, ixf, np.empty((2, n), np.int64),
            *new_queue(window, queue_from, scan_window, queue_cap))


def _line_aligned_zeros(rows: int, cols: int) -> np.ndarray:
    """A C-contiguous float array of zeros whose data starts on a 64-byte cache line (the tree: two
    32-byte siblings per line, so a prefetch of a line fetches both)."""
    buf = np.zeros(rows * cols + 8)
    skip = (-buf.ctypes.data % 64) // 8
    return buf[skip:skip + rows * cols].reshape(rows, cols)


@njit(cache=True, inline="always")
def key_gap(x_b: float, q: tuple) -> float:
    """A member's sum minus its key, for its value ``x_b`` and the query terms ``q``
    (:func:`query_terms`)."""
    return (x_b - q[3]) * q[4] - q[5]


@njit(cache=True, inline="always")
def tree_x(x_b: float, ixf: np.ndarray, b: int) -> float:
    """A value of the bucketed criterion ``b`` as the tree holds it: less its minimum at the build."""
    return x_b - ixf[LO + b]


@njit(cache=True, inline="always")
def node_gap(xr: float, q: tuple) -> float:
    """:func:`key_gap` less its constant ``-dr``, for ``xr`` = ``x_b`` less its minimum at the build
    (the tree's values), clamped to today's range: the least such gap under a tree node when ``xr``
    is the node's end that ``q`` picks."""
    return min(max(xr, q[1]), q[2]) * q[4]


@njit(cache=True, inline="always")
def node_key(bf: np.ndarray, i: int, q: tuple) -> float:
    """Lower bound of the sums under tree node ``i``, plus ``dr`` (``inf`` when it holds no member):
    its smallest key and :func:`node_gap` at its end. The constant ``dr`` (:func:`query_terms`)
    goes to the other side of the branch and bound's comparisons instead
    (:func:`planner.po_flat_index_query.ix_candidates`): a node's bound is then a clamp, a product
    and a sum."""
    return bf[i, 1] + node_gap(bf[i, q[0]], q)


@njit(cache=True, inline="always")
def query_terms(lo_b: float, hi_b: float, r_b: float, ix: tuple) -> tuple:
    """Terms of the bounds at a selection with ``x_b``'s range ``[lo_b, hi_b]`` and inverse span
    ``r_b``: a member's sum minus its key is ``(x_b - lo0) * d - dr`` (``d = r_b - r0``,
    ``dr = (lo_b - lo0) * r_b``, ``lo0`` and ``r0`` as built), linear in ``x_b``, so least at the
    smallest ``x_b`` of a node when ``d >= 0`` (column 0 of the tree) and at the largest otherwise
    (column 2), both clamped to today's range. Returned: that column, today's range less ``lo0``
    (the tree's clamp), ``lo0``, ``d`` and ``dr``."""
    ixi, ixf = ix[4], ix[5]
    b = ixi[CRIT]
    lo0, r0 = ixf[LO + b], ixf[R + b]
    d = r_b - r0
    return (0 if d >= 0 else 2, lo_b - lo0, hi_b - lo0, lo0, d, (lo_b - lo0) * r_b)


@njit(cache=True, inline="always")
def _tree_widen(bf: np.ndarray, i: int) -> None:
    """Leaf ``i`` took a member: its smallest ``x_b`` and key can only have fallen and its largest
    ``x_b`` risen, so each ancestor becomes its own values widened by the leaf's (no sibling is
    read), up to the first one they leave unchanged (its ancestors are unchanged too)."""
    lo, key, hi = bf[i, 0], bf[i, 1], bf[i, 2]
    i >>= 1
    while i >= 1 and (lo < bf[i, 0] or key < bf[i, 1] or hi > bf[i, 2]):
        bf[i, 0] = min(bf[i, 0], lo)
        bf[i, 1] = min(bf[i, 1], key)
        bf[i, 2] = max(bf[i, 2], hi)
        i >>= 1


@njit(cache=True, inline="always")
def _tree_raise(bf: np.ndarray, i: int) -> None:
    """Leaf ``i``'s key rose (its heap lost its root; the ``x_b`` columns keep the ranges since the
    build): the smallest keys on the path to the root recomputed from the children, up to the first
    node that keeps its own."""
    i >>= 1
    while i >= 1:
        a = min(bf[2 * i, 1], bf[2 * i + 1, 1])
        if a == bf[i, 1]:
            break  # an unchanged node leaves its ancestors unchanged
        bf[i, 1] = a
        i >>= 1


@njit(cache=True, inline="always")
def _bucket_of(v: float, ixf: np.ndarray, nb: int) -> int:
    t = (v - ixf[ORIGIN]) * ixf[INVW]
    t = min(max(t, 0.0), nb - 1.0)  # clamped: values outside the range built with go to the ends
    return int(t)


@njit(cache=True, inline="always")
def _key(a0: float, a1: float, a2: float, a3: float, ixf: np.ndarray) -> float:
    """The key of the criteria ``a``: their normalised sum with the ranges of the build."""
    s = 0.0
    for c, v in enumerate((a0, a1, a2, a3)):
        s += (v - ixf[LO + c]) * ixf[R + c]
    return s


@njit(cache=True, inline="always")
def _swap(hf: np.ndarray, hn: np.ndarray, s: int, t: int) -> None:
    k, v, cs = hf[s, 0], hf[s, 1], hn[0, s]
    hf[s, 0], hf[s, 1], hn[0, s] = hf[t, 0], hf[t, 1], hn[0, t]
    hf[t, 0], hf[t, 1], hn[0, t] = k, v, cs
    hn[1, hn[0, s]] = s
    hn[1, cs] = t


@njit(cache=True, inline="always")
def _sift_up(hf: np.ndarray, hn: np.ndarray, st: int, i: int) -> int:
    while i > 0:
        p = (i - 1) >> 1
        if hf[st + p, 0] <= hf[st + i, 0]:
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
        if c + 1 < cnt and hf[st + c + 1, 0] < hf[st + c, 0]:
            c += 1
        if hf[st + i, 0] <= hf[st + c, 0]:
            break
        _swap(hf, hn, st + i, st + c)
        i = c


@njit(cache=True, _nrt=False)  # called, not inlined: see "Compile time" in planner.po_flat
def _grow(k: int, ix: tuple) -> bool:
    """Move full bucket ``k`` to the end of the slots in use with twice the room; False if none is left."""
    hf, hn, bk, _, ixi, _, _, _, _, _ = ix
    cnt = bk[1, k]
    cap = 2 * bk[2, k] + 4
    dst = ixi[USED]
    if dst + cap > hf.shape[0]:
        return False
    src = bk[0, k]
    for i in range(cnt):
        hf[dst + i, 0] = hf[src + i, 0]
        hf[dst + i, 1] = hf[src + i, 1]
        c = hn[0, src + i]
        hn[0, dst + i] = c
        hn[1, c] = dst + i
    bk[0, k] = dst
    bk[2, k] = cap
    ixi[USED] = dst + cap
    return True


@njit(cache=True, inline="always")
def ix_insert(v: int, p: int, cn: np.ndarray, ix: tuple) -> None:
    """Member cell ``v`` at pool position ``p``, criteria ``cn[v]``, enters the index (if valid; a
    crowded end bucket or no room left invalidates it)."""
    hf, hn, bk, bf, ixi, ixf, _, _, _, _ = ix
    if ixi[VALID] == 0:
        return
    b = ixi[CRIT]
    xb = cn[v, b]
    k = _bucket_of(xb, ixf, ixi[NBUCKETS])
    cnt = bk[1, k]
    if (k == 0 or k == ixi[NBUCKETS] - 1) and cnt >= 4 * ixi[PERBUCKET] + 4:
        ixi[VALID] = 0  # the range drifted past the margin: rebuilt at a next selection
        return
    if cnt == bk[2, k] and not _grow(k, ix):
        ixi[VALID] = 0  # no room left: rebuilt (compacted) at a next selection
        return
    st = bk[0, k]
    s = st + cnt
    hf[s, 0] = _key(cn[v, 0], cn[v, 1], cn[v, 2], cn[v, 3], ixf)
    hf[s, 1] = xb
    hn[0, s] = p
    hn[1, p] = s
    hn[2, p] = k
    bk[1, k] = cnt + 1
    leaf = ixi[LEAVES] + k
    xr = tree_x(xb, ixf, b)
    if _sift_up(hf, hn, st, cnt) == 0 or xr < bf[leaf, 0] or xr > bf[leaf, 2]:
        bf[leaf, 0] = min(bf[leaf, 0], xr)
        bf[leaf, 1] = hf[st, 0]
        bf[leaf, 2] = max(bf[leaf, 2], xr)
        _tree_widen(bf, leaf)


@njit(cache=True, inline="always")
def ix_remove(p: int, ix: tuple) -> None:
    """The member at pool position ``p`` leaves the index (if valid)."""
    hf, hn, bk, bf, ixi, _, _, _, _, _ = ix
    if ixi[VALID] == 0:
        return
    k = hn[2, p]
    st = bk[0, k]
    cnt = bk[1, k] - 1
    bk[1, k] = cnt
    i = hn[1, p] - st
    if i != cnt:
        _swap(hf, hn, st + i, st + cnt)  # the last member fills the hole, then finds its place
        if _sift_up(hf, hn, st, i) == i:
            _sift_down(hf, hn, st, cnt, i)
    root = hf[st, 0] if cnt > 0 else np.inf
    leaf = ixi[LEAVES] + k
    if root != bf[leaf, 1]:
        bf[leaf, 1] = root
        _tree_raise(bf, leaf)


@njit(cache=True, inline="always")
def ix_move(src: int, dst: int, ix: tuple) -> None:
    """The member at pool position ``src`` moved to ``dst`` (the pool fills holes from its end)."""
    hn, ixi = ix[1], ix[4]
    if ixi[VALID] == 0:
        return
    s = hn[1, src]
    hn[0, s] = dst
    hn[1, dst] = s
    hn[2, dst] = hn[2, src]


@njit(cache=True, _nrt=False)  # called, not inlined: see "Compile time" in planner.po_flat
def ix_build(x: np.ndarray, count: int, lohi: np.ndarray, r0: float, r1: float, r2: float,
             r3: float, b: int, ix: tuple) -> None:
    """Build the index over the ``count`` pool members, bucketing criterion ``b``, with the current
    ranges ``lohi`` and inverse spans ``r0 .. r3``."""
    hf, hn, bk, bf, ixi, ixf, _, _, _, _ = ix
    n = hf.shape[0]
    for c in range(NCRIT):
        ixf[LO + c] = lohi[0, c]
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
        bf[i, 0] = np.inf
        bf[i, 1] = np.inf
        bf[i, 2] = -np.inf
    for k in range(nb):
        bk[1, k] = 0
    for i in range(count):
        k = _bucket_of(x[b, i], ixf, nb)
        hn[2, i] = k
        bk[1, k] += 1
    room = 0
    for k in range(nb):
        room += bk[1, k] + max(bk[1, k] // 2, 2)
    st = 0
    for k in range(nb):  # compact: room for half as many again (if all fit); a full bucket moves (_grow)
        bk[0, k] = st
        bk[2, k] = bk[1, k] + max(bk[1, k] // 2, 2) if room <= n else bk[1, k]
        st += bk[2, k]
        bk[1, k] = 0
    ixi[USED] = st
    for i in range(count):
        k = hn[2, i]
        s = bk[0, k] + bk[1, k]
        bk[1, k] += 1
        hf[s, 0] = _key(x[0, i], x[1, i], x[2, i], x[3, i], ixf)
        hf[s, 1] = x[b, i]
        hn[0, s] = i
        hn[1, i] = s
        xr = tree_x(x[b, i], ixf, b)
        bf[leaves + k, 0] = min(bf[leaves + k, 0], xr)
        bf[leaves + k, 2] = max(bf[leaves + k, 2], xr)
    for k in range(nb):  # Floyd's heap construction per bucket
        cnt = bk[1, k]
        for i in range((cnt >> 1) - 1, -1, -1):
            _sift_down(hf, hn, bk[0, k], cnt, i)
        if cnt > 0:
            bf[leaves + k, 1] = hf[bk[0, k], 0]
    for i in range(leaves - 1, 0, -1):
        bf[i, 0] = min(bf[2 * i, 0], bf[2 * i + 1, 0])
        bf[i, 1] = min(bf[2 * i, 1], bf[2 * i + 1, 1])
        bf[i, 2] = max(bf[2 * i, 2], bf[2 * i + 1, 2])
    ixi[VALID] = 1
    ixi[BUILDS] += 1


@njit(cache=True, inline="always")
def ix_ready(x: np.ndarray, count: int, lohi: np.ndarray, r0: float, r1: float, r2: float,
             r3: float, ix: tuple) -> bool:
    """At a selection, with exact ranges ``lohi`` and inverse spans ``r0 .. r3``: whether the index
    can select, (re)building it when the pool is large enough and it is invalid or its keys drifted.

    The keys were made with the ranges of the build (``lo0``, ``w0``); the sum with today's ranges
    differs from the key by ``x_b``'s term (bounded per node: :func:`query_terms`) and
    ``sum_{c != b} (x_c - lo_c) w_c - (x_c - lo0_c) w0_c``, linear in each ``x_c`` over today's
    ``[lo_c, hi_c]``, so between its values at the ends: their sums, ``SHIFT_LO`` and ``SHIFT_HI``
    (widened by ``1e-12``), bound every member's error, and the branch and bound uses them
    (:mod:`planner.po_flat_index_query`). A build happens when their spread exceeds the drift
    allowed; the bucketed criterion is then the one whose range has moved most often."""
    _, _, _, _, ixi, ixf, _, _, _, _ = ix
    if ixi[VALID] == 0 and 2 * count < ixi[MINCOUNT]:
        return False  # a small pool: not even the rates are kept (they start at half the size)
    for c in range(NCRIT):
        moved = lohi[0, c] != ixf[PLO + c] or lohi[1, c] != ixf[PHI + c]
        rate = ixf[RATE + c] * DECAY + (1.0 if moved else 0.0)
        ixf[RATE + c] = rate if rate > 1e-100 else 0.0  # never subnormal: that arithmetic is ~100x slower
        ixf[PLO + c] = lohi[0, c]
        ixf[PHI + c] = lohi[1, c]
    if ixi[VALID] != 0:
        b = ixi[CRIT]
        lo_sum = 0.0
        hi_sum = 0.0
        for c in range(NCRIT):
            if c != b:
                w = r0 if c == 0 else r1 if c == 1 else r2 if c == 2 else r3
                lo, hi, lo0, w0 = lohi[0, c], lohi[1, c], ixf[LO + c], ixf[R + c]
                t1 = -(lo - lo0) * w0
                t2 = (hi - lo) * w - (hi - lo0) * w0
                lo_sum += min(t1, t2)
                hi_sum += max(t1, t2)
        if hi_sum - lo_sum <= ixf[DRIFTV]:
            ixf[SHIFT_LO] = lo_sum - 1e-12
            ixf[SHIFT_HI] = hi_sum + 1e-12
            return True
        ixi[VALID] = 0
    if count < ixi[MINCOUNT]:
        return False
    b = 0
    for c in range(1, NCRIT):
        if ixf[RATE + c] > ixf[RATE + b]:
            b = c
    ix_build(x, count, lohi, r0, r1, r2, r3, b, ix)
    ixf[SHIFT_LO] = -1e-12
    ixf[SHIFT_HI] = 1e-12
    return True
