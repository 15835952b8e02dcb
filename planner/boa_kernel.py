"""BOA* for two objectives (lexicographic open list, one g2_min per state, lazy pruning); see
:mod:`planner.mosearch`.

The open list is an array-based ``ARITY``-ary heap of rows ``(f1, f2, id, g1, g2)`` ordered
lexicographically by ``(f1, f2, id)`` (ties by creation order), written out in the search loop
rather than through the generic helpers of :mod:`planner.label_heap`: the loop then runs on arrays
it never rebinds, so numba emits no reference counting in it (which took about a quarter of the
time). The arrays grow by doubling *between* runs of that loop (:func:`boa_kernel` resumes it after
each growth), from the state it leaves in them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.label_heap import ARITY, BOA_ROW, STATUS_OK, STATUS_TOO_MANY, grow_f, grow_f2

#: Return code of :func:`_boa_loop` when an array is full (``boa_kernel`` grows it and resumes).
_NEED_ROOM = 2
#: Moves per state in the successor tables.
_MOVES = 8
# Slots of the loop's saved state (an int64 array): heap size, labels, solutions, expanded, peak.
_HSIZE, _NLAB, _NSOL, _EXPANDED, _PEAK = 0, 1, 2, 3, 4


@njit(cache=True)
def _boa_loop(succ, c1, c2, h1, h2, goal, tol2, one_eps, max_labels,  # noqa: ANN001, ANN202, PLR0913
              st, par, hp, sols, solg, g2min, state):
    """Run BOA* from the saved ``state`` until the open list empties (``STATUS_OK``), the label bound
    is passed (``STATUS_TOO_MANY``) or an array is full (``_NEED_ROOM``: before a pop, so the caller
    can grow the arrays and call again). No array is rebound in here."""
    hsize = state[_HSIZE]
    nlab = state[_NLAB]
    nsol = state[_NSOL]
    expanded = state[_EXPANDED]
    peak = state[_PEAK]
    cap = st.shape[0]
    hcap = hp.shape[0]
    status = STATUS_OK
    while hsize > 0:
        if (nlab + _MOVES > cap and cap < max_labels) or hsize + _MOVES >= hcap or nsol == sols.shape[0]:
            status = _NEED_ROOM
            break
        f2 = hp[0, 1]
        lab = int(hp[0, 2])
        g1 = hp[0, 3]
        g2 = hp[0, 4]
        s = st[lab]
        # pop: sift the last row down from the root (children of i: ARITY i + 1 ..)
        hsize -= 1
        if hsize > 0:
            x0 = hp[hsize, 0]
            x1 = hp[hsize, 1]
            x2 = hp[hsize, 2]
            x3 = hp[hsize, 3]
            x4 = hp[hsize, 4]
            i = 0
            while True:
                c = ARITY * i + 1
                if c >= hsize:
                    break
                b = c
                b0 = hp[c, 0]
                b1 = hp[c, 1]
                b2 = hp[c, 2]
                for q in range(c + 1, min(c + ARITY, hsize)):
                    q0 = hp[q, 0]
                    if q0 < b0 or (q0 == b0 and (hp[q, 1] < b1 or (hp[q, 1] == b1 and hp[q, 2] < b2))):
                        b = q
                        b0 = q0
                        b1 = hp[q, 1]
                        b2 = hp[q, 2]
                if b0 < x0 or (b0 == x0 and (b1 < x1 or (b1 == x1 and b2 < x2))):
                    for z in range(BOA_ROW):
                        hp[i, z] = hp[b, z]
                    i = b
                else:
                    break
            hp[i, 0] = x0
            hp[i, 1] = x1
            hp[i, 2] = x2
            hp[i, 3] = x3
            hp[i, 4] = x4
        # (1 + eps) f2 may overflow to inf for a huge eps: before the first solution g2min[goal]
        # is inf too, and inf >= inf must not prune (every label would go)
        if g2 + tol2 >= g2min[s] or (nsol > 0 and one_eps * f2 + tol2 >= g2min[goal]):
            continue
        g2min[s] = g2
        expanded += 1
        if s == goal:
            sols[nsol] = lab
            solg[nsol, 0] = g1
            solg[nsol, 1] = g2
            nsol += 1
            continue
        for k in range(_MOVES):
            t = succ[s, k]
            if t < 0:
                continue
            ht1 = h1[t]
            if ht1 == np.inf:
                continue
            ng2 = g2 + c2[s, k]
            if ng2 + tol2 >= g2min[t]:
                continue
            nf2 = ng2 + h2[t]
            if nsol > 0 and one_eps * nf2 + tol2 >= g2min[goal]:
                continue
            ng1 = g1 + c1[s, k]
            if nlab == cap:  # only when cap == max_labels (the loop makes room otherwise)
                status = STATUS_TOO_MANY
                break
            st[nlab] = t
            par[nlab] = lab
            nf1 = ng1 + ht1
            fid = float(nlab)
            # push: sift up from the end
            i = hsize
            while i > 0:
                p = (i - 1) // ARITY
                p0 = hp[p, 0]
                if nf1 < p0 or (nf1 == p0 and (nf2 < hp[p, 1] or (nf2 == hp[p, 1] and fid < hp[p, 2]))):
                    for z in range(BOA_ROW):
                        hp[i, z] = hp[p, z]
                    i = p
                else:
                    break
            hp[i, 0] = nf1
            hp[i, 1] = nf2
            hp[i, 2] = fid
            hp[i, 3] = ng1
            hp[i, 4] = ng2
            hsize += 1
            peak = max(peak, hsize)
            nlab += 1
        if status == STATUS_TOO_MANY:
            break
    state[_HSIZE] = hsize
    state[_NLAB] = nlab
    state[_NSOL] = nsol
    state[_EXPANDED] = expanded
    state[_PEAK] = peak
    return status


@njit(cache=True)
def boa_kernel(succ, c1, c2, h1, h2, start, goal, tol2, eps, max_labels):  # noqa: ANN001, ANN201
    """BOA*; returns (status, solution labels, label cell, label parent, expanded, generated, open
    peak, solution costs).

    Labels keep only their cell and parent (``int32`` each, for the paths), in arrays that grow by
    doubling. The open list (rows ``(f1, f2, id, g1, g2)``, the cell is ``st[id]``) grows by doubling
    with the number of *open* labels, not of all labels. ``open peak`` is the largest number of
    open rows; ``solution costs`` is ``(g1, g2)`` of each solution label, summed along its path in
    path order (so equal to the path's costs summed from the start).
    """
    cap = min(1024, max_labels)
    st = np.empty(cap, dtype=np.int32)
    par = np.empty(cap, dtype=np.int32)
    hp = np.empty((1024, BOA_ROW))
    sols = np.empty(64, dtype=np.int32)
    solg = np.empty((64, 2))
    g2min = np.full(succ.shape[0], np.inf)
    st[0] = start
    par[0] = -1
    hp[0, 0] = h1[start]
    hp[0, 1] = h2[start]
    hp[0, 2] = 0.0
    hp[0, 3] = 0.0
    hp[0, 4] = 0.0
    state = np.ones(5, dtype=np.int64)  # one open row, one label, no solution yet
    state[_NSOL] = 0
    state[_EXPANDED] = 0
    one_eps = 1.0 + eps
    while True:
        status = _boa_loop(succ, c1, c2, h1, h2, goal, tol2, one_eps, max_labels, st, par, hp, sols, solg,
                           g2min, state)
        if status != _NEED_ROOM:
            break
        if state[_NLAB] + _MOVES > cap and cap < max_labels:
            cap = min(2 * cap, max_labels)
            st = grow_f(st, cap)
            par = grow_f(par, cap)
        if state[_HSIZE] + _MOVES >= hp.shape[0]:
            hp = grow_f2(hp, 2 * hp.shape[0])
        if state[_NSOL] == sols.shape[0]:
            sols = grow_f(sols, 2 * sols.shape[0])
            solg = grow_f2(solg, 2 * solg.shape[0])
    nsol = state[_NSOL]
    nlab = state[_NLAB]
    return status, sols[:nsol], st[:nlab], par[:nlab], state[_EXPANDED], nlab, state[_PEAK], solg[:nsol]
