"""Textbook A* (``astar``): distance only, exact shortest path, goal test at expansion.

``f = g + h`` with ``h`` the octile distance to the goal (the exact 8-connected distance on an
empty grid: consistent, and tighter than straight-line distance). Ties on ``f`` go to the larger
``g`` (the node nearer the goal), then to the smaller flat index ``row * W + col``; successors are generated in
the documented neighbour order of :mod:`planner.grid`. Stale heap entries are skipped lazily.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

from planner.grid import NEIGHBOUR_OFFSETS, step_lengths_m
from planner.problem import SearchOutput, SearchProblem

SQRT2_M1 = math.sqrt(2.0) - 1.0


@njit(cache=True, inline="always")
def _octile(r: int, c: int, gr: int, gc: int, cell: float, diag_m1: float) -> float:
    """Octile distance ``cell * (max + (d - 1) * min)``, ``d`` the diagonal/straight cost ratio."""
    dr = abs(r - gr)
    dc = abs(c - gc)
    if dr > dc:
        return cell * (dr + diag_m1 * dc)
    return cell * (dc + diag_m1 * dr)


@njit(cache=True)
def trace_back(parent: np.ndarray, start: int, goal: int) -> np.ndarray:
    """Flat path from ``start`` to ``goal`` following one parent pointer per cell back from the goal."""
    length = 1
    v = goal
    while v != start:
        v = parent[v]
        length += 1
    path = np.empty(length, np.int64)
    v = goal
    for i in range(length - 1, -1, -1):
        path[i] = v
        v = parent[v]
    return path


@njit(cache=True, inline="always")
def _before(fa: float, ga: float, va: int, fb: float, gb: float, vb: int) -> bool:
    """Heap order: smaller f, then larger g, then smaller flat index."""
    if fa != fb:
        return fa < fb
    if ga != gb:
        return ga > gb
    return va < vb


@njit(cache=True)
def astar_kernel(
    passable: np.ndarray, height: int, width: int, offsets: np.ndarray, step: np.ndarray,
    corner_cutting: bool, start: int, goal: int, cell: float, diag_m1: float = SQRT2_M1,
) -> tuple[np.ndarray, int]:
    """A* on the grid; returns (flat path, expansions); empty path if unreachable.

    Successors are generated on the fly from the flat ``passable`` mask in the order of
    ``offsets`` with the same rules as :func:`planner.grid.neighbour_table` (a 1-byte mask stays
    in cache where the 32-byte-per-cell successor table does not). The open list is a binary heap
    kept in three parallel arrays (f, g, node) inside this kernel, grown by doubling; stale
    entries (a cell pushed again with a smaller g) are skipped when popped. ``diag_m1`` is the
    heuristic's diagonal cost ratio minus one (sqrt(2) - 1 for the step lengths the planner uses;
    the benchmark passes 0 with unit diagonal steps to search pyastar2d's metric).
    """
    n = passable.shape[0]
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    done = np.zeros(n, np.bool_)
    cap = 1024
    hf = np.empty(cap)
    hg = np.empty(cap)
    hv = np.empty(cap, np.int64)
    size = 0
    g[start] = 0.0
    gr = goal // width
    gc = goal - gr * width
    hf[0] = _octile(start // width, start % width, gr, gc, cell, diag_m1)
    hg[0] = 0.0
    hv[0] = start
    size = 1
    expansions = 0
    found = False
    while size > 0:
        g0, q = hg[0], hv[0]
        size -= 1
        if size > 0:  # move the last entry to the root and sift it down
            lf, lg, lv = hf[size], hg[size], hv[size]
            i = 0
            while True:
                c = 2 * i + 1
                if c >= size:
                    break
                if c + 1 < size and _before(hf[c + 1], hg[c + 1], hv[c + 1], hf[c], hg[c], hv[c]):
                    c += 1
                if _before(hf[c], hg[c], hv[c], lf, lg, lv):
                    hf[i], hg[i], hv[i] = hf[c], hg[c], hv[c]
                    i = c
                else:
                    break
            hf[i], hg[i], hv[i] = lf, lg, lv
        if done[q] or g0 > g[q]:
            continue
        done[q] = True
        expansions += 1
        if q == goal:
            found = True
            break
        qr = q // width
        qc = q - qr * width
        for k in range(8):
            dr = offsets[k, 0]
            dc = offsets[k, 1]
            r = qr + dr
            c = qc + dc
            if r < 0 or r >= height or c < 0 or c >= width:
                continue
            j = r * width + c
            if not passable[j]:
                continue
            if dr != 0 and dc != 0 and not corner_cutting:
                if not (passable[j - dc] and passable[j - dr * width]):
                    continue
            ng = g0 + step[k]
            if ng < g[j]:  # never true for an expanded cell: the heuristic is consistent
                g[j] = ng
                parent[j] = q
                nf = ng + _octile(r, c, gr, gc, cell, diag_m1)
                if size == cap:
                    cap *= 2
                    nhf = np.empty(cap)
                    nhg = np.empty(cap)
                    nhv = np.empty(cap, np.int64)
                    nhf[:size] = hf[:size]
                    nhg[:size] = hg[:size]
                    nhv[:size] = hv[:size]
                    hf, hg, hv = nhf, nhg, nhv
                i = size
                size += 1
                while i > 0:  # sift up
                    p = (i - 1) >> 1
                    if _before(nf, ng, j, hf[p], hg[p], hv[p]):
                        hf[i], hg[i], hv[i] = hf[p], hg[p], hv[p]
                        i = p
                    else:
                        break
                hf[i], hg[i], hv[i] = nf, ng, j
    if not found:
        return np.empty(0, np.int64), expansions
    return trace_back(parent, start, goal), expansions


def search(problem: SearchProblem) -> SearchOutput:
    """Textbook A* on a prepared problem (see the module docstring)."""
    cm = problem.scenario.costmap
    step = step_lengths_m(cm.cell_size_m)
    # A trivial call with the real arrays compiles (or loads from the cache) the specialisation
    # for exactly these argument types, so that time_s excludes JIT compilation.
    passable = cm.passable.ravel()
    args = (passable, cm.shape[0], cm.shape[1], NEIGHBOUR_OFFSETS, step, problem.corner_cutting)
    astar_kernel(*args, problem.start_index, problem.start_index, cm.cell_size_m)
    t0 = time.perf_counter()
    path, expansions = astar_kernel(*args, problem.start_index, problem.goal_index, cm.cell_size_m)
    elapsed = time.perf_counter() - t0
    paths = [problem.cells(path)] if len(path) else []
    return SearchOutput(paths, int(expansions), elapsed)
