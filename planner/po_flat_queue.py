"""The next choices of the flat kernel's selection (:mod:`planner.po_flat_pool`): a short sorted
queue that answers most selections without the score index's branch and bound, or, on a large
pool without an index (``astar-po``'s front), without a vector pass over the whole pool.

When the index selects (:func:`planner.po_flat_pool._index_select`), its branch and bound runs
with a wider slack, the ``window`` ``w``; when a pool of at least :data:`SCAN_FROM` members is
scanned, every member within the scans' window (:data:`SCAN_WINDOW`, used as ``w`` below) of the
smallest approximate score is scored exactly (:func:`planner.po_flat_pool._scan_fill`, ``w``
narrowed when too many are). Every member whose exact score is below
``T = s* + w`` (``s*`` the smallest, less :data:`planner.po_flat_pool.SCORE_SLACK`: the branch and
bound's guarantee holds up to the scores' rounding) is kept here, sorted by ``(score, entry
order)``, at most :data:`QCAP` of them (:data:`BOX_QCAP` in the box kernel; past that, ``T`` is
lowered to the first score not kept).
The queue holds *every* member whose score is below ``T``, and keeps holding them:

* the members that enter between two selections (:func:`nq_note`, at most :data:`QPEND`) are
  scored exactly at the next one and kept if below ``T``;
* a member's score depends only on its criteria and the pool's ranges. When the ranges move, every
  score changes by a term per criterion that is linear in the member's value over the new range,
  so by at least the sum of those terms' smaller ends, whatever the member: ``T`` is lowered by
  that sum (:func:`nq_state`), the entries are scored again (:func:`nq_rescore`) and re-sorted, and
  those no longer below ``T`` dropped (:func:`nq_sort`);
* a kept member that left, or left and came back with other criteria or another entry order, is
  recognised when it comes first (its cell is no longer at its pool position with the same
  criteria and order) and skipped; the first live entry stays first until it leaves, so a
  selection changes nothing.

So the first live entry is the exact argmin of ``(score, entry order)`` over the whole pool, the
choice the vector pass makes. A queue run dry, too many entries between two selections, or a
selection by another path (:func:`nq_off`) end it; the next index selection or large scan fills
it again. On the 1000x1000 goal map it answers 74.6-78.9 % of the selections up to 80 M expansions and
56.3-59.8 % from 120 M on, where the ranges move at 59.8-63.0 % of them
(``python -m benchmarks.bench_score_index --ranges``); the index's branch and bound runs for the rest.
On ``astar-po``'s front there (no index: its members churn) a simulation of the queue in Python
(a scratch script, exact scores recomputed at every step) put its answers at 76.1 %, 88.4 % and
84.0 % of 3,000 selections from 3 M, 10 M and 30 M expansions (fronts of 1,141, 2,678 and 2,892
cells), each a vector pass over the front saved.

Arrays (``nq`` is ``(qf, qx, qi)``): ``qf`` float: the ranges the scores were made with (``lo``
then ``hi`` of each criterion), ``T``, the two windows, the entries' scores; ``qx`` (NCRIT,
capacity) the entries' criteria; ``qi`` int: validity, first and end entry, pending count,
selections answered, fills and range moves followed so far, the pool size from which scans fill
it, then the pending cells, then per entry its cell and entry order.
"""

from __future__ import annotations

import numpy as np
from numba import njit

NCRIT = 4
#: Entries kept at most (goal map, following the moves, window 1e-3: 8 entries 0.840, 16 0.818, 32 0.836).
QCAP = 16
#: Entries kept at most by the box kernel's queue (:mod:`planner.po_box`), over the whole open list:
#: more members lie near the least score there than on the front, and a queue of 16 ran dry at 15 % of
#: the selections at 20 M expansions of the goal map (64 entries: 0.906 of the time per expansion
#: over expansions 20-22 M, 1.002 over 100-102 M, ``benchmarks/ab_kernel.py``).
BOX_QCAP = 64
#: Members that may enter between two selections before the queue gives up (a cell has 8 successors).
QPEND = 16
#: Default window, in units of the normalised sum (0 turns the queue off). On the 1000x1000 goal map
#: (``benchmarks/ab_kernel.py --b-options '{"window": W}'``, expansions 10-30 M, against the index
#: without the queue; 32 entries and the queue ending when the ranges move): 3e-5 0.944, 1e-4 0.906,
#: 3e-4 0.876, 1e-3 0.839, 3e-3 0.914, 1e-2 1.258; following the moves, 16 entries: 3e-4 0.877,
#: 1e-3 0.818, 3e-3 0.866.
WINDOW = 1e-3
#: Window of the fills from a vector pass (:func:`planner.po_flat_pool._scan_fill`). On
#: ``astar-po``'s front on the goal map (``benchmarks/ab_kernel.py --b-options '{"window": W}'``,
#: expansions 3-5 M, against 1e-3 when one window served both): 1e-4 1.233, 3e-4 1.124, 3e-3 0.925,
#: 1e-2 0.924, 3e-2 0.943. The index's selections keep :data:`WINDOW` (3e-3 there: 0.866 against 0.818).
SCAN_WINDOW = 3e-3
#: ``qf`` slots: the ranges the scores were made with (8), ``T``, the window, the scans' window, the
#: entries' scores.
QLO, QHI, QT, QWIN, QSWIN, QSC = 0, 4, 8, 9, 10, 11
#: Pool size from which the selection's vector pass fills the queue too (:func:`planner.po_flat_pool._scan_fill`),
#: so that a pool too churned for the index (``astar-po``'s front) is not scanned whole at every
#: selection. Smaller pools are scanned: a pass over a few hundred members costs about what the
#: queue's upkeep does.
SCAN_FROM = 512
#: ``qi`` slots: validity, first entry, end entry, pending count, selections answered, fills, range
#: moves followed, the pool size from which scans fill the queue; then the pending cells; then per
#: entry ``e`` its cell (``QCELL + 2 e``) and entry order (``QORD + 2 e``), so that no slot's place
#: depends on the queue's capacity (``qx.shape[1]``).
QVALID, QHEAD, QEND, QNPEND, QHITS, QFILLS, QMOVED, QFROM, QPENDS = 0, 1, 2, 3, 4, 5, 6, 7, 8
QCELL = QPENDS + QPEND
QORD = QCELL + 1
#: What :func:`nq_state` finds: no queue, the same ranges, or ranges that moved (the entries must be scored again).
NQ_OFF, NQ_SAME, NQ_MOVED = 0, 1, 2


def new_queue(window: float = WINDOW, scan_from: int = SCAN_FROM, scan_window: float = SCAN_WINDOW,
              cap: int = QCAP) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arrays ``(qf, qx, qi)`` of an empty queue, filled by the index's selections with ``window``
    and, from ``scan_from`` members on, by the vector pass's with ``scan_window`` (a window of 0:
    never filled; ``window`` 0 turns both off), at most ``cap`` entries; ``qx`` (NCRIT, cap) holds
    the entries' criteria."""
    cap = max(int(cap), 1)
    qf = np.zeros(QSC + cap)
    qf[QWIN] = max(float(window), 0.0)
    qf[QSWIN] = max(float(scan_window), 0.0) if qf[QWIN] > 0.0 else 0.0
    qi = np.zeros(QCELL + 2 * cap, np.int64)
    qi[QFROM] = max(int(scan_from), 2)
    return qf, np.zeros((NCRIT, cap)), qi


@njit(cache=True, inline="always")
def nq_note(v: int, qi: np.ndarray) -> None:
    """Cell ``v`` entered the pool: scored at the next selection (if the queue is live)."""
    if qi[QVALID] != 0:
        k = qi[QNPEND]
        if k < QPEND:
            qi[QPENDS + k] = v
            qi[QNPEND] = k + 1
        else:
            qi[QVALID] = 0


@njit(cache=True, inline="always")
def nq_off(qi: np.ndarray) -> None:
    """End the queue (a selection by another path)."""
    qi[QVALID] = 0
    qi[QNPEND] = 0


@njit(cache=True, inline="always")
def norm_term(x: float, lo: float, span: float) -> float:
    """A criterion's term of the paper's normalised sum, ``(x - lo) / span`` (none without a span):
    the one definition, for :func:`planner.po_flat_pool._exact_score` and the queue."""
    return (x - lo) / span if span > 0 else 0.0


@njit(cache=True, inline="always")
def nq_state(lohi: np.ndarray, slack: float, qf: np.ndarray, qi: np.ndarray) -> int:
    """Whether the queue can answer with the ranges ``lohi``: :data:`NQ_OFF`, :data:`NQ_SAME`, or
    :data:`NQ_MOVED`. Ranges that moved change every score by a term per criterion, linear in the
    member's value over the new range, so at least by the sum of those terms' smaller ends: ``T``
    is lowered by that (and by ``slack``, the rounding) and the new ranges saved; the caller then
    scores the entries again (:func:`nq_sort`)."""
    if qi[QVALID] == 0:
        qi[QNPEND] = 0
        return NQ_OFF
    same = True
    for c in range(NCRIT):
        same = same and lohi[0, c] == qf[QLO + c] and lohi[1, c] == qf[QHI + c]
    if same:
        return NQ_SAME
    shift = 0.0
    for c in range(NCRIT):
        lo0, lo1 = qf[QLO + c], lohi[0, c]
        s0, s1 = qf[QHI + c] - lo0, lohi[1, c] - lo1
        at_lo = -norm_term(lo1, lo0, s0)  # the new term is 0 at the new minimum
        at_hi = norm_term(lohi[1, c], lo1, s1) - norm_term(lohi[1, c], lo0, s0)
        shift += min(at_lo, at_hi)
        qf[QLO + c] = lo1
        qf[QHI + c] = lohi[1, c]
    qf[QT] += shift - slack
    qi[QMOVED] += 1
    return NQ_MOVED


@njit(cache=True, inline="always")
def nq_rescore(lohi: np.ndarray, qf: np.ndarray, qx: np.ndarray, qi: np.ndarray) -> None:
    """The entries' exact scores with the ranges ``lohi``: the sums of
    :func:`planner.po_flat_pool._exact_score` in its order (criterion by criterion), here one
    criterion at a time over all entries, so that the divisions run as vectors."""
    head, end = qi[QHEAD], qi[QEND]
    for e in range(head, end):
        qf[QSC + e] = 0.0
    for c in range(NCRIT):
        lo = lohi[0, c]
        span = lohi[1, c] - lo
        for e in range(head, end):
            qf[QSC + e] += norm_term(qx[c, e], lo, span)


@njit(cache=True, inline="always")
def _copy(src: int, dst: int, qf: np.ndarray, qx: np.ndarray, qi: np.ndarray) -> None:
    """Entry ``src`` into slot ``dst``."""
    qf[QSC + dst] = qf[QSC + src]
    for c in range(NCRIT):
        qx[c, dst] = qx[c, src]
    qi[QCELL + 2 * dst] = qi[QCELL + 2 * src]
    qi[QORD + 2 * dst] = qi[QORD + 2 * src]


@njit(cache=True, inline="always")
def _after(i: int, s: float, o: int, qf: np.ndarray, qi: np.ndarray) -> bool:
    """Whether entry ``i`` comes after score ``s`` and entry order ``o``."""
    return qf[QSC + i] > s or (qf[QSC + i] == s and qi[QORD + 2 * i] > o)


@njit(cache=True, inline="always")
def _exclude(s: float, qf: np.ndarray, qi: np.ndarray) -> None:
    """A member of score ``s`` is not kept: ``T`` becomes at most ``s``, and entries not below it go."""
    t = min(qf[QT], s)
    qf[QT] = t
    e = qi[QEND]
    while e > qi[QHEAD] and qf[QSC + e - 1] >= t:
        e -= 1
    qi[QEND] = e


@njit(cache=True, inline="always")
def nq_sort(qf: np.ndarray, qx: np.ndarray, qi: np.ndarray) -> None:
    """Order the entries again by their new scores (insertion: they were nearly in order), and drop
    those not below ``T``."""
    head, end = qi[QHEAD], qi[QEND]
    for i in range(head + 1, end):
        s, o = qf[QSC + i], qi[QORD + 2 * i]
        j = i
        while j > head and _after(j - 1, s, o, qf, qi):
            j -= 1
        if j < i:
            x0, x1, x2, x3, v = qx[0, i], qx[1, i], qx[2, i], qx[3, i], qi[QCELL + 2 * i]
            for k in range(i, j, -1):
                _copy(k - 1, k, qf, qx, qi)
            qf[QSC + j] = s
            qx[0, j], qx[1, j], qx[2, j], qx[3, j] = x0, x1, x2, x3
            qi[QCELL + 2 * j] = v
            qi[QORD + 2 * j] = o
    _exclude(qf[QT], qf, qi)


@njit(cache=True, inline="always")
def nq_keep(s: float, p: int, x: np.ndarray, pid: np.ndarray, pord: np.ndarray, qf: np.ndarray, qx: np.ndarray,
            qi: np.ndarray) -> None:
    """Keep the member at pool position ``p``, of exact score ``s < T``, in ``(score, order)`` order."""
    head, end = qi[QHEAD], qi[QEND]
    cap = qx.shape[1]
    if end == cap and head > 0:  # move the live entries to the front
        for i in range(head, end):
            _copy(i, i - head, qf, qx, qi)
        end -= head
        head = 0
        qi[QHEAD], qi[QEND] = head, end
    o = pord[p]
    if end == cap:  # full: the last score goes (with its ties), or this one is not kept
        last = qf[QSC + end - 1]
        if s >= last:
            _exclude(s, qf, qi)
            return
        _exclude(last, qf, qi)
        end = qi[QEND]
    i = end
    while i > head and _after(i - 1, s, o, qf, qi):
        _copy(i - 1, i, qf, qx, qi)
        i -= 1
    qf[QSC + i] = s
    for c in range(NCRIT):
        qx[c, i] = x[c, p]
    qi[QCELL + 2 * i] = pid[p]
    qi[QORD + 2 * i] = o
    qi[QEND] = end + 1


@njit(cache=True, _nrt=False)  # called, not inlined: see "Compile time" in planner.po_flat
def nq_fill(least: float, x: np.ndarray, pid: np.ndarray, pord: np.ndarray, lohi: np.ndarray, cand: np.ndarray,
            score: np.ndarray, ncand: int, slack: float, window: float, qf: np.ndarray, qx: np.ndarray,
            qi: np.ndarray) -> None:
    """Fill the queue from a selection: ``cand[:ncand]`` the pool positions of every member whose
    exact score (``score[:ncand]``) is within ``window`` (the index's or the scans') of the
    smallest, ``least``, less ``slack`` (the selected one among them: it stays first until it leaves
    the pool)."""
    for c in range(NCRIT):
        qf[QLO + c] = lohi[0, c]
        qf[QHI + c] = lohi[1, c]
    qf[QT] = least + window - slack
    qi[QHEAD] = 0
    qi[QEND] = 0
    qi[QNPEND] = 0
    qi[QVALID] = 1
    qi[QFILLS] += 1
    for i in range(ncand):
        if score[i] < qf[QT]:
            nq_keep(score[i], cand[i], x, pid, pord, qf, qx, qi)


@njit(cache=True, inline="always")
def nq_first(x: np.ndarray, pid: np.ndarray, pord: np.ndarray, pos: np.ndarray, count: int, qf: np.ndarray,
             qx: np.ndarray, qi: np.ndarray) -> int:
    """Pool position of the first live entry (the entries before it, gone from the pool, are
    dropped; the members that entered since the last selection are kept first, by the caller,
    which has the exact score: ``qi[QPENDS:QPENDS + qi[QNPEND]]``), or -1 when none is left (the
    queue then ends)."""
    qi[QNPEND] = 0
    while qi[QHEAD] < qi[QEND]:
        e = qi[QHEAD]
        v = qi[QCELL + 2 * e]
        p = pos[v]
        if 0 <= p < count and pid[p] == v and pord[p] == qi[QORD + 2 * e]:
            same = True
            for c in range(NCRIT):
                same = same and x[c, p] == qx[c, e]
            if same:  # stays first until it leaves: a selection changes nothing
                qi[QHITS] += 1
                return p
        qi[QHEAD] = e + 1
    qi[QVALID] = 0
    return -1
