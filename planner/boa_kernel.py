"""BOA* for two objectives (lexicographic open list, one g2_min per state, lazy pruning) over the label
rows of :mod:`planner.label_heap`; see :mod:`planner.mosearch`."""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.label_heap import BOA_ROW, STATUS_OK, STATUS_TOO_MANY, append_int, grow_f, grow_f2, heap_pop, heap_push


@njit(cache=True)
def boa_kernel(succ, c1, c2, h1, h2, start, goal, tol2, eps, max_labels):  # noqa: ANN001, ANN201
    """BOA*; returns (status, solution labels, label cell, label parent, expanded, generated, open peak).

    Labels keep only their cell and parent (``int32`` each, for the paths), in arrays that grow by
    doubling. The open list is an array-based ``ARITY``-ary heap of rows ``(f1, f2, id, g1, g2)``
    (the cell is ``st[id]``) that grows by doubling with the number of *open* labels, not of all
    labels; the row past the end is scratch. ``open peak`` is the largest number of open rows.
    """
    cap = min(1024, max_labels)
    st = np.empty(cap, dtype=np.int32)
    par = np.empty(cap, dtype=np.int32)
    hp = np.empty((min(1024, max_labels) + 1, BOA_ROW))
    n = succ.shape[0]
    g2min = np.full(n, np.inf)
    sols = np.empty(64, dtype=np.int32)
    nsol = 0
    st[0] = start
    par[0] = -1
    hp[0, 0] = h1[start]
    hp[0, 1] = h2[start]
    hp[0, 2] = 0.0
    hp[0, 3] = 0.0
    hp[0, 4] = 0.0
    hsize = 1
    peak = 1
    nlab = 1
    expanded = 0
    one_eps = 1.0 + eps
    while hsize > 0:
        f2 = hp[0, 1]
        lab = int(hp[0, 2])
        g1 = hp[0, 3]
        g2 = hp[0, 4]
        s = st[lab]
        hsize = heap_pop(hp, hsize, 3, BOA_ROW)
        # (1 + eps) f2 may overflow to inf for a huge eps: before the first solution g2min[goal]
        # is inf too, and inf >= inf must not prune (every label would go)
        if g2 + tol2 >= g2min[s] or (nsol > 0 and one_eps * f2 + tol2 >= g2min[goal]):
            continue
        g2min[s] = g2
        expanded += 1
        if s == goal:
            sols, nsol = append_int(sols, nsol, lab)
            continue
        for k in range(8):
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
            if nlab == cap:
                if cap >= max_labels:
                    return STATUS_TOO_MANY, sols[:nsol], st[:nlab], par[:nlab], expanded, nlab, peak
                cap = min(2 * cap, max_labels)
                st = grow_f(st, cap)
                par = grow_f(par, cap)
            if hsize + 1 == hp.shape[0]:
                hp = grow_f2(hp, 2 * hsize + 1)
            st[nlab] = t
            par[nlab] = lab
            tmp = hp.shape[0] - 1
            hp[tmp, 0] = ng1 + ht1
            hp[tmp, 1] = nf2
            hp[tmp, 2] = nlab
            hp[tmp, 3] = ng1
            hp[tmp, 4] = ng2
            hsize = heap_push(hp, hsize, 3, BOA_ROW)
            peak = max(peak, hsize)
            nlab += 1
    return STATUS_OK, sols[:nsol], st[:nlab], par[:nlab], expanded, nlab, peak
