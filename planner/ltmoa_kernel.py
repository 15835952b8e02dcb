"""LTMOA* for three or more objectives: per-cell truncated fronts (linked lists; 2-D staircases with
binary search for three objectives) over the label rows of :mod:`planner.label_heap`; see :mod:`planner.mosearch`."""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.label_heap import STATUS_OK, STATUS_TOO_MANY, append_int, grow_f, grow_f2, heap_pop, heap_push


@njit(cache=True)
def _truncated_dominated(head, nxt, vec, s, v, tol, scale):  # noqa: ANN001, ANN202
    """Whether ``v`` (truncated cost) is weakly dominated by the truncated front of cell ``s``.

    A front vector ``u`` weakly dominates ``v`` when ``u[j] <= scale * v[j] + tol[j]`` for all j.
    """
    node = head[s]
    m = v.shape[0]
    while node >= 0:
        ok = True
        for j in range(m):
            if vec[node, j] > scale * v[j] + tol[j]:
                ok = False
                break
        if ok:
            return True
        node = nxt[node]
    return False


@njit(cache=True)
def _list_insert(head, nxt, vec, npool, free, s, v):  # noqa: ANN001, ANN202
    """Insert ``v`` into cell ``s``'s linked-list front, unlinking the vectors it weakly dominates
    (exactly) onto the free list; returns ``(npool, free, nxt, vec)`` (the pool may grow)."""
    m = v.shape[0]
    prev = -1
    node = head[s]
    while node >= 0:
        after = nxt[node]
        gone = True
        for j in range(m):
            if v[j] > vec[node, j]:
                gone = False
                break
        if gone:
            if prev < 0:
                head[s] = after
            else:
                nxt[prev] = after
            nxt[node] = free
            free = node
        else:
            prev = node
        node = after
    if free >= 0:
        node = free
        free = nxt[free]
    else:
        if npool == nxt.shape[0]:
            nxt = grow_f(nxt, 2 * npool)
            vec = grow_f2(vec, 2 * npool)
        node = npool
        npool += 1
    for j in range(m):
        vec[node, j] = v[j]
    nxt[node] = head[s]
    head[s] = node
    return npool, free, nxt, vec


@njit(cache=True, inline="always")
def _stair_dominated(p0, p1, base, size, x0, x1):  # noqa: ANN001, ANN202
    """Whether a staircase block holds a vector ``u`` with ``u0 <= x0`` and ``u1 <= x1``.

    A staircase is a 2-D front sorted by the first coordinate (ascending, so the second is
    descending): the last entry with ``u0 <= x0`` has the smallest ``u1`` among those.
    """
    lo = 0
    hi = size
    while lo < hi:
        mid = (lo + hi) >> 1
        if p0[base + mid] <= x0:
            lo = mid + 1
        else:
            hi = mid
    return lo > 0 and p1[base + lo - 1] <= x1


@njit(cache=True)
def _stair_insert(p0, p1, fst, fsz, fcap, npool, s, v0, v1):  # noqa: ANN001, ANN202
    """Insert ``(v0, v1)`` (not dominated by the block) into cell ``s``'s staircase, dropping the
    entries it weakly dominates; blocks that outgrow their room move to the pool's end.

    Returns the (possibly reallocated) pool arrays and the pool's new fill.
    """
    base = fst[s]
    n = fsz[s]
    lo = 0
    hi = n
    while lo < hi:  # first entry with u0 >= v0
        mid = (lo + hi) >> 1
        if p0[base + mid] < v0:
            lo = mid + 1
        else:
            hi = mid
    q = lo
    while q < n and p1[base + q] >= v1:  # entries from lo on with u1 >= v1 are dominated
        q += 1
    if q > lo:  # overwrite the first dominated entry, close the gap
        p0[base + lo] = v0
        p1[base + lo] = v1
        gap = q - lo - 1
        if gap:
            for i in range(q, n):
                p0[base + i - gap] = p0[base + i]
                p1[base + i - gap] = p1[base + i]
        fsz[s] = n - gap
        return p0, p1, npool
    if n == fcap[s]:  # move the block to the end of the pool with twice the room
        cap = max(4, 2 * n)
        if npool + cap > p0.shape[0]:
            size = max(2 * p0.shape[0], npool + cap)
            p0 = grow_f(p0, size)
            p1 = grow_f(p1, size)
        for i in range(n):
            p0[npool + i] = p0[base + i]
            p1[npool + i] = p1[base + i]
        base = npool
        fst[s] = base
        fcap[s] = cap
        npool += cap
    for i in range(n, lo, -1):
        p0[base + i] = p0[base + i - 1]
        p1[base + i] = p1[base + i - 1]
    p0[base + lo] = v0
    p1[base + lo] = v1
    fsz[s] = n + 1
    return p0, p1, npool


@njit(cache=True)
def ltmoa_kernel(succ, costs, heur, start, goal, tol, eps, max_labels):  # noqa: ANN001, ANN201
    """LTMOA*; ``costs`` is (d, n, 8), ``heur`` (d, n); returns like :func:`boa_kernel`."""
    d = costs.shape[0]
    m = d - 1
    n = succ.shape[0]
    cap = min(1024, max_labels)
    st = np.empty(cap, dtype=np.int32)
    par = np.empty(cap, dtype=np.int32)
    lg = np.empty((cap, d))
    # heap rows: f[0..d-1], label id
    keys = np.empty((cap + 1, d + 1))
    hsize = 0
    # truncated fronts: linked lists in a pool
    head = np.full(n, -1, dtype=np.int64)
    nxt = np.empty(1024, dtype=np.int64)
    vec = np.empty((1024, m))
    npool = 0
    free = -1
    ttol = tol[1:].copy()
    # three objectives: the truncated fronts are 2-D staircases in one pool (binary search)
    stair = m == 2
    fst = np.zeros(n if stair else 1, dtype=np.int64)
    fsz = np.zeros(n if stair else 1, dtype=np.int64)
    fcap = np.zeros(n if stair else 1, dtype=np.int64)
    sp0 = np.empty(4096 if stair else 1)
    sp1 = np.empty(4096 if stair else 1)
    snpool = 0
    sols = np.empty(64, dtype=np.int32)
    nsol = 0
    st[0] = start
    par[0] = -1
    for j in range(d):
        lg[0, j] = 0.0
        keys[0, j] = heur[j, start]
    keys[0, d] = 0.0
    hsize = 1
    nlab = 1
    expanded = 0
    one_eps = 1.0 + eps
    tr = np.empty(m)
    ftr = np.empty(m)
    ng = np.empty(d)
    tmp = cap  # scratch row index in keys
    while hsize > 0:
        lab = int(keys[0, d])
        for j in range(m):
            ftr[j] = keys[0, j + 1]
        hsize = heap_pop(keys, hsize, d + 1, d + 1)
        s = st[lab]
        for j in range(m):
            tr[j] = lg[lab, j + 1]
        if stair:
            if _stair_dominated(sp0, sp1, fst[s], fsz[s], tr[0] + ttol[0], tr[1] + ttol[1]):
                continue
            if _stair_dominated(sp0, sp1, fst[goal], fsz[goal], one_eps * ftr[0] + ttol[0],
                                one_eps * ftr[1] + ttol[1]):
                continue
            sp0, sp1, snpool = _stair_insert(sp0, sp1, fst, fsz, fcap, snpool, s, tr[0], tr[1])
        else:
            if _truncated_dominated(head, nxt, vec, s, tr, ttol, 1.0):
                continue
            if _truncated_dominated(head, nxt, vec, goal, ftr, ttol, one_eps):
                continue
            npool, free, nxt, vec = _list_insert(head, nxt, vec, npool, free, s, tr)
        expanded += 1
        if s == goal:
            sols, nsol = append_int(sols, nsol, lab)
            continue
        for k in range(8):
            t = succ[s, k]
            if t < 0 or heur[0, t] == np.inf:
                continue
            for j in range(d):
                ng[j] = lg[lab, j] + costs[j, s, k]
            for j in range(m):
                tr[j] = ng[j + 1]
                ftr[j] = ng[j + 1] + heur[j + 1, t]
            if stair:
                if _stair_dominated(sp0, sp1, fst[t], fsz[t], tr[0] + ttol[0], tr[1] + ttol[1]):
                    continue
                if _stair_dominated(sp0, sp1, fst[goal], fsz[goal], one_eps * ftr[0] + ttol[0],
                                    one_eps * ftr[1] + ttol[1]):
                    continue
            else:
                if _truncated_dominated(head, nxt, vec, t, tr, ttol, 1.0):
                    continue
                if _truncated_dominated(head, nxt, vec, goal, ftr, ttol, one_eps):
                    continue
            if nlab == cap:
                if cap >= max_labels:
                    return STATUS_TOO_MANY, sols[:nsol], st[:nlab], par[:nlab], expanded, nlab
                newcap = min(2 * cap, max_labels)
                st = grow_f(st, newcap)
                par = grow_f(par, newcap)
                lg = grow_f2(lg, newcap)
                nk = np.empty((newcap + 1, d + 1))
                nk[:hsize] = keys[:hsize]
                keys = nk
                cap = newcap
                tmp = cap
            st[nlab] = t
            par[nlab] = lab
            for j in range(d):
                lg[nlab, j] = ng[j]
                keys[tmp, j] = ng[j] + heur[j, t]
            keys[tmp, d] = nlab
            hsize = heap_push(keys, hsize, d + 1, d + 1)
            nlab += 1
    return STATUS_OK, sols[:nsol], st[:nlab], par[:nlab], expanded, nlab
