"""Backward Dijkstra over a successor table, compiled: the exact cost-to-goal heuristics of
:mod:`planner.mosearch`.

The reversed graph is built once per table and shared by the objectives (:func:`reverse_moves`):
in one pass over the table as a fixed-width table of the moves into each state when no state has
more moves into it than the table has columns (grids and the heading lattice), else as a CSR
(:func:`reverse_table`). Each objective is then one Dijkstra with an indexed 4-ary heap
(decrease-key, at most one entry per state). Zero-cost moves are ordinary edges. On a 100x100 map
this takes about a tenth of the time of building a ``scipy.sparse`` matrix and running
``scipy.sparse.csgraph.dijkstra`` per objective, and it never allocates ``O(edges)`` floats.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _csr(succ):  # noqa: ANN001, ANN202
    """The CSR of :func:`reverse_table`."""
    n, m = succ.shape
    ptr = np.zeros(n + 1, dtype=np.int64)
    for s in range(n):
        for k in range(m):
            t = succ[s, k]
            if t >= 0:
                ptr[t + 1] += 1
    for t in range(n):
        ptr[t + 1] += ptr[t]
    fill = ptr[:-1].copy()
    src = np.empty(ptr[n], dtype=np.int32)
    move = np.empty(ptr[n], dtype=np.int8)
    for s in range(n):
        for k in range(m):
            t = succ[s, k]
            if t >= 0:
                j = fill[t]
                src[j] = s
                move[j] = k
                fill[t] = j + 1
    return ptr, src, move


@njit(cache=True)
def reverse_table(succ):  # noqa: ANN001, ANN201
    """``(ptr, src, move)``: the moves into state ``t`` are ``succ[src[j], move[j]] == t`` for
    ``ptr[t] <= j < ptr[t + 1]``."""
    return _csr(succ)


@njit(cache=True)
def _reverse(succ, c1, c2, with_cost):  # noqa: ANN001, ANN202
    """:func:`reverse_moves`; with ``with_cost`` also the largest ``|c1|`` and ``|c2|`` over the moves."""
    n, m = succ.shape
    count = np.zeros(n + 1, dtype=np.int64)
    src = np.empty(n * m, dtype=np.int32)
    move = np.empty(n * m, dtype=np.int8)
    big1 = 0.0
    big2 = 0.0
    wide = False
    for s in range(n):
        for k in range(m):
            t = succ[s, k]
            if t >= 0:
                if with_cost:
                    big1 = max(big1, abs(c1[s, k]))
                    big2 = max(big2, abs(c2[s, k]))
                i = count[t]
                if i < m:
                    src[t * m + i] = s
                    move[t * m + i] = k
                    count[t] = i + 1
                else:
                    wide = True
    if wide:
        ptr, src, move = _csr(succ)
        return ptr, src, move, 0, big1, big2
    return count, src, move, m, big1, big2


@njit(cache=True)
def reverse_moves(succ):  # noqa: ANN001, ANN201
    """``(ptr, src, move, stride)``, the moves into each state for :func:`backward_dijkstra`: with
    ``stride > 0`` the moves into ``t`` are ``succ[src[j], move[j]] == t`` for
    ``t * stride <= j < t * stride + ptr[t]`` (in the order of ``succ``'s rows); with ``stride ==
    0`` the CSR of :func:`reverse_table` (when a state has more moves into it than ``succ`` has
    columns)."""
    none = np.zeros((1, 1))
    ptr, src, move, stride, _, _ = _reverse(succ, none, none, False)
    return ptr, src, move, stride


@njit(cache=True)
def reverse_moves_max(succ, c1, c2):  # noqa: ANN001, ANN201
    """:func:`reverse_moves` plus the largest ``|c1[s, k]|`` and ``|c2[s, k]|`` over the moves of
    ``succ`` (0 without moves), from the same pass: what :func:`planner.mosearch.tolerances` needs,
    and the pass brings both cost tables into the cache for the Dijkstras that follow."""
    return _reverse(succ, c1, c2, True)


@njit(cache=True)
def backward_dijkstra(ptr, src, move, cost, goal, stride=0):  # noqa: ANN001, ANN201
    """Cost-to-``goal`` of every state over the reversed graph (``inf`` where it cannot reach it);
    ``(ptr, src, move, stride)`` from :func:`reverse_moves` (or :func:`reverse_table`, stride 0).

    Indexed 4-ary heap (shallower than a binary one; a node's children are adjacent):
    ``heap``/``key`` hold each queued state and its distance side by side (no indirection in the
    comparisons), ``pos`` its place (-1 not queued, -2 settled).
    """
    n = ptr.shape[0] - 1
    dist = np.full(n, np.inf)
    pos = np.full(n, -1, dtype=np.int32)
    heap = np.empty(n, dtype=np.int32)
    key = np.empty(n)
    dist[goal] = 0.0
    heap[0] = goal
    key[0] = 0.0
    pos[goal] = 0
    size = 1
    while size > 0:
        u = heap[0]
        du = key[0]
        pos[u] = -2
        size -= 1
        if size > 0:  # sift the last entry down from the root
            x = heap[size]
            kx = key[size]
            i = 0
            while True:
                c = 4 * i + 1
                if c >= size:
                    break
                if c + 3 < size:  # four children: a branch-free minimum
                    k0 = key[c]
                    k1 = key[c + 1]
                    k2 = key[c + 2]
                    k3 = key[c + 3]
                    b01 = c + 1 if k1 < k0 else c
                    m01 = min(k0, k1)
                    b23 = c + 3 if k3 < k2 else c + 2
                    m23 = min(k2, k3)
                    b = b23 if m23 < m01 else b01
                    kb = min(m01, m23)
                else:
                    b = c
                    kb = key[c]
                    for q in range(c + 1, size):
                        if key[q] < kb:
                            b = q
                            kb = key[q]
                if kb < kx:
                    heap[i] = heap[b]
                    key[i] = kb
                    pos[heap[i]] = i
                    i = b
                else:
                    break
            heap[i] = x
            key[i] = kx
            pos[x] = i
        if stride > 0:
            lo = u * stride
            hi = lo + ptr[u]
        else:
            lo = ptr[u]
            hi = ptr[u + 1]
        for j in range(lo, hi):
            v = src[j]
            # no test for settled states: costs are non-negative, so nd >= du >= dist[v] for them
            nd = du + cost[v, move[j]]
            if nd < dist[v]:
                dist[v] = nd
                i = pos[v]
                if i < 0:
                    i = size
                    size += 1
                while i > 0:  # sift up
                    p = (i - 1) // 4
                    if key[p] > nd:
                        heap[i] = heap[p]
                        key[i] = key[p]
                        pos[heap[i]] = i
                        i = p
                    else:
                        break
                heap[i] = v
                key[i] = nd
                pos[v] = i
    return dist
