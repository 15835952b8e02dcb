"""The next choices of the flat kernel's index selection (:mod:`planner.po_flat_pool`) while the
pool's ranges stay put: a short sorted queue that answers most selections without the score
index's branch and bound.

A member's exact score depends only on its criteria and the pool's ranges (the minimum and
maximum of each criterion over the pool). While the eight range values stay exactly as they were,
no member's score changes; a selection then only has to consider the members that entered since
the last one. So when the index selects (:func:`planner.po_flat_pool._index_select`), its branch
and bound is run with a wider slack, the ``window`` ``w``, and every member whose exact score is
below ``T = s* + w`` (``s*`` the smallest, less :data:`planner.po_flat_pool.SCORE_SLACK`: the
branch and bound's guarantee holds up to the scores' rounding) is kept here, sorted by
``(score, entry order)``, at most :data:`QCAP` of them (past that, ``T`` is lowered to the first
score not kept). The queue holds *every* member whose score is below ``T``:

* at a next selection with the same ranges (bit for bit), the members that entered meanwhile
  (:func:`nq_note`, at most :data:`QPEND`) are scored exactly and kept if below ``T``;
* a kept member that left, or left and came back with other criteria or another entry order, is
  recognised when it comes first (its cell is no longer at its pool position with the same
  criteria and order) and skipped;

so the first live entry is the exact argmin of ``(score, entry order)`` over the whole pool, the
choice the vector pass makes. Ranges that moved, a queue run dry, too many entries between two
selections, or a selection by another path (:func:`nq_off`) end it; the next index selection
fills it again.

Arrays (``nq`` is ``(qf, qi)``): ``qf`` float: the ranges of the fill (``lo`` then ``hi`` of each
criterion), ``T``, the window, then per entry its score and its four criteria; ``qi`` int:
validity, first and end entry, pending count, selections answered and fills so far, then per entry
its cell and entry order, then the pending cells.
"""

from __future__ import annotations

import numpy as np
from numba import njit

NCRIT = 4
#: Entries kept at most.
QCAP = 32
#: Members that may enter between two selections before the queue gives up (a cell has 8 successors).
QPEND = 16
#: Default window, in units of the normalised sum (0 turns the queue off). On the 1000x1000 goal map
#: (``benchmarks/ab_kernel.py --b-options '{"window": W}'``, expansions 10-30 M, against the index
#: without the queue): 3e-5 0.944, 1e-4 0.906, 3e-4 0.876, 1e-3 0.839, 3e-3 0.914, 1e-2 1.258.
WINDOW = 1e-3
#: ``qf`` slots: the fill's ranges (8), ``T``, the window, the entries' scores, their criteria (4 rows).
QLO, QHI, QT, QWIN, QSC = 0, 4, 8, 9, 10
QX = QSC + QCAP
QF_LEN = QX + NCRIT * QCAP
#: ``qi`` slots: validity, first entry, end entry, pending count, hits, fills, cells, orders, pending.
QVALID, QHEAD, QEND, QNPEND, QHITS, QFILLS, QCELL = 0, 1, 2, 3, 4, 5, 6
QORD = QCELL + QCAP
QPENDS = QORD + QCAP
QI_LEN = QPENDS + QPEND


def new_queue(window: float = WINDOW) -> tuple[np.ndarray, np.ndarray]:
    """Arrays of an empty queue with the given window (0: never filled)."""
    qf = np.zeros(QF_LEN)
    qf[QWIN] = max(float(window), 0.0)
    return qf, np.zeros(QI_LEN, np.int64)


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
    """End the queue (a selection by another path, or ranges that moved)."""
    qi[QVALID] = 0
    qi[QNPEND] = 0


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
def nq_keep(s: float, p: int, x: np.ndarray, pid: np.ndarray, pord: np.ndarray, qf: np.ndarray,
          qi: np.ndarray) -> None:
    """Keep the member at pool position ``p``, of exact score ``s < T``, in ``(score, order)`` order."""
    head, end = qi[QHEAD], qi[QEND]
    if end == QCAP and head > 0:  # move the live entries to the front
        for i in range(head, end):
            j = i - head
            qf[QSC + j] = qf[QSC + i]
            for c in range(NCRIT):
                qf[QX + c * QCAP + j] = qf[QX + c * QCAP + i]
            qi[QCELL + j] = qi[QCELL + i]
            qi[QORD + j] = qi[QORD + i]
        end -= head
        head = 0
        qi[QHEAD], qi[QEND] = head, end
    o = pord[p]
    if end == QCAP:  # full: the last score goes (with its ties), or this one is not kept
        last = qf[QSC + end - 1]
        if s >= last:
            _exclude(s, qf, qi)
            return
        _exclude(last, qf, qi)
        end = qi[QEND]
    i = end
    while i > head and (qf[QSC + i - 1] > s or (qf[QSC + i - 1] == s and qi[QORD + i - 1] > o)):
        qf[QSC + i] = qf[QSC + i - 1]
        for c in range(NCRIT):
            qf[QX + c * QCAP + i] = qf[QX + c * QCAP + i - 1]
        qi[QCELL + i] = qi[QCELL + i - 1]
        qi[QORD + i] = qi[QORD + i - 1]
        i -= 1
    qf[QSC + i] = s
    for c in range(NCRIT):
        qf[QX + c * QCAP + i] = x[c, p]
    qi[QCELL + i] = pid[p]
    qi[QORD + i] = o
    qi[QEND] = end + 1


@njit(cache=True, inline="always")
def nq_fill(least: float, x: np.ndarray, pid: np.ndarray, pord: np.ndarray, lohi: np.ndarray, cand: np.ndarray,
            score: np.ndarray, ncand: int, slack: float, qf: np.ndarray, qi: np.ndarray) -> None:
    """Fill the queue from a selection: ``cand[:ncand]`` the pool positions of every member whose
    exact score (``score[:ncand]``) is within the window of the smallest, ``least``, less ``slack``
    (the selected one among them: it stays first until it leaves the pool)."""
    for c in range(NCRIT):
        qf[QLO + c] = lohi[0, c]
        qf[QHI + c] = lohi[1, c]
    qf[QT] = least + qf[QWIN] - slack
    qi[QHEAD] = 0
    qi[QEND] = 0
    qi[QNPEND] = 0
    qi[QVALID] = 1
    qi[QFILLS] += 1
    for i in range(ncand):
        p = cand[i]
        if score[i] < qf[QT]:
            nq_keep(score[i], p, x, pid, pord, qf, qi)


@njit(cache=True, inline="always")
def nq_live(lohi: np.ndarray, qf: np.ndarray, qi: np.ndarray) -> bool:
    """Whether the queue can answer with these ranges (the fill's, bit for bit); it ends if not."""
    if qi[QVALID] == 0:
        qi[QNPEND] = 0
        return False
    for c in range(NCRIT):
        if lohi[0, c] != qf[QLO + c] or lohi[1, c] != qf[QHI + c]:
            nq_off(qi)
            return False
    return True


@njit(cache=True, inline="always")
def nq_first(x: np.ndarray, pid: np.ndarray, pord: np.ndarray, pos: np.ndarray, count: int, qf: np.ndarray,
             qi: np.ndarray) -> int:
    """Pool position of the first live entry (the entries before it, gone from the pool, are
    dropped; the members that entered since the last selection are kept first, by the caller,
    which has the exact score: ``qi[QPENDS:QPENDS + qi[QNPEND]]``), or -1 when none is left (the
    queue then ends)."""
    qi[QNPEND] = 0
    while qi[QHEAD] < qi[QEND]:
        e = qi[QHEAD]
        v = qi[QCELL + e]
        p = pos[v]
        if 0 <= p < count and pid[p] == v and pord[p] == qi[QORD + e]:
            same = True
            for c in range(NCRIT):
                same = same and x[c, p] == qf[QX + c * QCAP + e]
            if same:  # stays first until it leaves: a selection changes nothing
                qi[QHITS] += 1
                return p
        qi[QHEAD] = e + 1
    qi[QVALID] = 0
    return -1
