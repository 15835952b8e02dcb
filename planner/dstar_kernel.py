"""The compiled kernels of D* Lite (:mod:`planner.dstar_lite`): fixed-point costs, the lazy-deletion
heap of keys, ``UpdateVertex``, ``ComputeShortestPath``, cell updates and path extraction."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Fixed-point costs: a straight move costs UNIT, a diagonal DIAG = round(sqrt(2) * UNIT).
UNIT = 1 << 30
DIAG = round(math.sqrt(2.0) * UNIT)
#: "Unreachable" in the integer cost arrays (far above any path cost, far below int64 overflow).
INF = 1 << 62


@njit(cache=True, inline="always")
def octile_units(a: int, b: int, width: int) -> int:
    """Octile distance between flat cells ``a`` and ``b`` in fixed-point units."""
    ar = a // width
    br = b // width
    dr = abs(ar - br)
    dc = abs((a - ar * width) - (b - br * width))
    if dr > dc:
        return (dr - dc) * UNIT + dc * DIAG
    return (dc - dr) * UNIT + dr * DIAG


@njit(cache=True, inline="always")
def _less(a1: int, a2: int, av: int, b1: int, b2: int, bv: int) -> bool:
    """Key order: smaller k1, then smaller k2, then smaller flat index."""
    if a1 != b1:
        return a1 < b1
    if a2 != b2:
        return a2 < b2
    return av < bv


@njit(cache=True, inline="always")
def _neighbour(
    u: int, k: int, passable: np.ndarray, height: int, width: int, offsets: np.ndarray, corner_cutting: bool
) -> int:
    """Cell reached from ``u`` by move ``k``, or -1 when that move does not exist (off the grid,
    either end impassable, or a diagonal past a blocked side cell without corner cutting)."""
    if not passable[u]:
        return -1
    dr = offsets[k, 0]
    dc = offsets[k, 1]
    ur = u // width
    r = ur + dr
    c = u - ur * width + dc
    if r < 0 or r >= height or c < 0 or c >= width:
        return -1
    v = r * width + c
    if not passable[v]:
        return -1
    if dr != 0 and dc != 0 and not corner_cutting:
        if not (passable[v - dc] and passable[v - dr * width]):
            return -1
    return v


@njit(cache=True, inline="always")
def _live(i: int, hv: np.ndarray, hs: np.ndarray, inq: np.ndarray, stamp: np.ndarray) -> bool:
    v = hv[i]
    return inq[v] and hs[i] == stamp[v]


@njit(cache=True)
def _sift_down(i: int, size: int, hk1: np.ndarray, hk2: np.ndarray, hv: np.ndarray, hs: np.ndarray) -> None:
    a1, a2, av, ast = hk1[i], hk2[i], hv[i], hs[i]
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and _less(hk1[c + 1], hk2[c + 1], hv[c + 1], hk1[c], hk2[c], hv[c]):
            c += 1
        if _less(hk1[c], hk2[c], hv[c], a1, a2, av):
            hk1[i], hk2[i], hv[i], hs[i] = hk1[c], hk2[c], hv[c], hs[c]
            i = c
        else:
            break
    hk1[i], hk2[i], hv[i], hs[i] = a1, a2, av, ast


@njit(cache=True)
def _compact(
    size: int, hk1: np.ndarray, hk2: np.ndarray, hv: np.ndarray, hs: np.ndarray, inq: np.ndarray,
    stamp: np.ndarray,
) -> int:
    """Drop dead entries and re-heapify; returns the new size (at most one entry per cell)."""
    j = 0
    for i in range(size):
        if _live(i, hv, hs, inq, stamp):
            hk1[j], hk2[j], hv[j], hs[j] = hk1[i], hk2[i], hv[i], hs[i]
            j += 1
    for i in range(j // 2 - 1, -1, -1):
        _sift_down(i, j, hk1, hk2, hv, hs)
    return j


@njit(cache=True)
def _push(
    v: int, k1: int, k2: int, size: int, hk1: np.ndarray, hk2: np.ndarray, hv: np.ndarray,
    hs: np.ndarray, inq: np.ndarray, stamp: np.ndarray, key1: np.ndarray, key2: np.ndarray,
) -> int:
    """Insert ``v`` with key ``(k1, k2)`` (any older entry of ``v`` dies); returns the new size."""
    stamp[v] += 1
    inq[v] = True
    key1[v] = k1
    key2[v] = k2
    if size == hk1.shape[0]:
        size = _compact(size, hk1, hk2, hv, hs, inq, stamp)
    i = size
    size += 1
    while i > 0:
        p = (i - 1) >> 1
        if _less(k1, k2, v, hk1[p], hk2[p], hv[p]):
            hk1[i], hk2[i], hv[i], hs[i] = hk1[p], hk2[p], hv[p], hs[p]
            i = p
        else:
            break
    hk1[i], hk2[i], hv[i], hs[i] = k1, k2, v, stamp[v]
    return size


@njit(cache=True)
def _clean_top(
    size: int, hk1: np.ndarray, hk2: np.ndarray, hv: np.ndarray, hs: np.ndarray, inq: np.ndarray,
    stamp: np.ndarray,
) -> int:
    """Pop dead entries off the root until it is live or the heap is empty; returns the size."""
    while size > 0 and not _live(0, hv, hs, inq, stamp):
        size -= 1
        if size > 0:
            hk1[0], hk2[0], hv[0], hs[0] = hk1[size], hk2[size], hv[size], hs[size]
            _sift_down(0, size, hk1, hk2, hv, hs)
    return size


@njit(cache=True)
def update_vertex(
    u: int, size: int, g: np.ndarray, rhs: np.ndarray, start: int, km: int, width: int,
    hk1: np.ndarray, hk2: np.ndarray, hv: np.ndarray, hs: np.ndarray, inq: np.ndarray, stamp: np.ndarray,
    key1: np.ndarray, key2: np.ndarray,
) -> int:
    """The paper's UpdateVertex: queue ``u`` with its key iff it is locally inconsistent."""
    if g[u] != rhs[u]:
        m = min(g[u], rhs[u])
        k1 = m + octile_units(start, u, width) + km
        if inq[u] and key1[u] == k1 and key2[u] == m:
            return size
        return _push(u, k1, m, size, hk1, hk2, hv, hs, inq, stamp, key1, key2)
    inq[u] = False
    return size


@njit(cache=True)
def _best_rhs(
    u: int, g: np.ndarray, passable: np.ndarray, height: int, width: int, offsets: np.ndarray,
    step: np.ndarray, corner_cutting: bool,
) -> int:
    """``min over moves u -> s' of c(u, s') + g(s')``."""
    best = INF
    for k in range(8):
        v = _neighbour(u, k, passable, height, width, offsets, corner_cutting)
        if v >= 0:
            c = step[k] + g[v]
            if c < best:
                best = c
    return best


@njit(cache=True)
def compute_kernel(
    passable: np.ndarray, height: int, width: int, offsets: np.ndarray, step: np.ndarray,
    corner_cutting: bool, start: int, goal: int, km: int, size: int, g: np.ndarray, rhs: np.ndarray,
    key1: np.ndarray, key2: np.ndarray, inq: np.ndarray, stamp: np.ndarray,
    hk1: np.ndarray, hk2: np.ndarray, hv: np.ndarray, hs: np.ndarray,
) -> tuple[int, int]:
    """The paper's ComputeShortestPath (optimised version); returns (heap size, expansions)."""
    expansions = 0
    while True:
        size = _clean_top(size, hk1, hk2, hv, hs, inq, stamp)
        ms = min(g[start], rhs[start])
        if size == 0:
            break
        t1, t2, u = hk1[0], hk2[0], hv[0]
        if not (_less(t1, t2, 0, ms + km, ms, 0) or rhs[start] > g[start]):  # strict on (k1, k2)
            break
        m = min(g[u], rhs[u])
        n1 = m + octile_units(start, u, width) + km
        if _less(t1, t2, 0, n1, m, 0):  # key went up since it was queued (k_m or start moved)
            size = _push(u, n1, m, size, hk1, hk2, hv, hs, inq, stamp, key1, key2)
            continue
        expansions += 1
        if g[u] > rhs[u]:  # overconsistent: settle u and relax its predecessors
            g[u] = rhs[u]
            inq[u] = False
            gu = g[u]
            for k in range(8):
                s = _neighbour(u, k, passable, height, width, offsets, corner_cutting)
                if s >= 0 and s != goal:
                    c = step[k] + gu
                    if c < rhs[s]:
                        rhs[s] = c
                        size = update_vertex(s, size, g, rhs, start, km, width,
                                              hk1, hk2, hv, hs, inq, stamp, key1, key2)
        else:  # underconsistent: raise u and repair whoever depended on it
            g_old = g[u]
            g[u] = INF
            for k in range(8):
                s = _neighbour(u, k, passable, height, width, offsets, corner_cutting)
                if s >= 0 and s != goal and rhs[s] == step[k] + g_old:
                    rhs[s] = _best_rhs(s, g, passable, height, width, offsets, step, corner_cutting)
                    size = update_vertex(s, size, g, rhs, start, km, width,
                                          hk1, hk2, hv, hs, inq, stamp, key1, key2)
            # rhs(u) does not depend on g(u) (no self-moves): only its queue state changes.
            size = update_vertex(u, size, g, rhs, start, km, width,
                                  hk1, hk2, hv, hs, inq, stamp, key1, key2)
    return size, expansions


@njit(cache=True)
def update_cells_kernel(
    flat_cells: np.ndarray, values: np.ndarray, passable: np.ndarray, height: int, width: int,
    offsets: np.ndarray, step: np.ndarray, corner_cutting: bool, start: int, goal: int, km: int, size: int,
    mark: np.ndarray, g: np.ndarray, rhs: np.ndarray, key1: np.ndarray,
    key2: np.ndarray, inq: np.ndarray, stamp: np.ndarray, hk1: np.ndarray, hk2: np.ndarray,
    hv: np.ndarray, hs: np.ndarray,
) -> tuple[int, int]:
    """Write new passability values, then update every vertex whose outgoing edges may have
    changed (the 3 x 3 block around each changed cell); returns (heap size, cells changed)."""
    affected = np.empty(9 * flat_cells.shape[0], np.int64)
    count = 0
    changed = 0
    for i in range(flat_cells.shape[0]):
        x = flat_cells[i]
        if passable[x] == values[i]:
            continue
        passable[x] = values[i]
        changed += 1
        xr = x // width
        xc = x - xr * width
        for r in range(max(xr - 1, 0), min(xr + 2, height)):
            for c in range(max(xc - 1, 0), min(xc + 2, width)):
                j = r * width + c
                if not mark[j]:
                    mark[j] = True
                    affected[count] = j
                    count += 1
    for i in range(count):
        u = affected[i]
        mark[u] = False
        if u != goal:
            rhs[u] = _best_rhs(u, g, passable, height, width, offsets, step, corner_cutting)
            size = update_vertex(u, size, g, rhs, start, km, width,
                                  hk1, hk2, hv, hs, inq, stamp, key1, key2)
    return size, changed


@njit(cache=True)
def extract_path(
    passable: np.ndarray, height: int, width: int, offsets: np.ndarray, step: np.ndarray,
    corner_cutting: bool, start: int, goal: int, g: np.ndarray, rhs: np.ndarray,
) -> tuple[np.ndarray, int]:
    """Follow ``argmin c(s, s') + g(s')`` from the start (first in neighbour order on ties);
    returns (flat path, diagonal moves), an empty path when the goal is unreachable."""
    n = passable.shape[0]
    empty = np.empty(0, np.int64)
    if not passable[start] or not passable[goal] or (start != goal and rhs[start] == INF):
        return empty, 0
    path = np.empty(n, np.int64)
    path[0] = start
    diagonals = 0
    cur = start
    size = 1
    while cur != goal:
        best = INF
        nxt = -1
        kbest = -1
        for k in range(8):
            v = _neighbour(cur, k, passable, height, width, offsets, corner_cutting)
            if v >= 0:
                c = step[k] + g[v]
                if c < best:
                    best = c
                    nxt = v
                    kbest = k
        if nxt < 0 or size == n:  # cannot happen after compute_kernel; guard against a loop
            return empty, 0
        if step[kbest] != UNIT:
            diagonals += 1
        path[size] = nxt
        size += 1
        cur = nxt
    return path[:size].copy(), diagonals


# --------------------------------------------------------------------------------------------
# Python wrapper
# --------------------------------------------------------------------------------------------
