"""The open list's Pareto front for the indexed A*-PO kernel: witnesses in linked lists, dominator and
dominated-front queries over the k-d tree of :mod:`planner.po_tree`, nodes entering and leaving."""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.po_tree import _agg_add, _agg_remove, _dominates_row


@njit(cache=True)
def _find_dominator(x: int, cn: np.ndarray, state: np.ndarray, omin: np.ndarray, rect: np.ndarray,
                    links: np.ndarray, width: int, k: int, stack_n: np.ndarray) -> int:
    """A member (``state == 1``; the front) whose criteria dominate those of ``x``, or -1
    (``omin``: the members' per-node lower bounds; subtrees whose lower corner is
    above ``x`` in some criterion cannot hold one). The 8 neighbours of ``x`` are tried first:
    on a grid they are the likeliest dominators (similar ``h`` and ``e``, often a smaller ``g``)."""
    height = state.shape[0] // width
    xr = x // width
    xc = x - xr * width
    for dr in range(-1, 2):
        r = xr + dr
        if r < 0 or r >= height:
            continue
        for dc in range(-1, 2):
            col = xc + dc
            if col < 0 or col >= width or (dr == 0 and dc == 0):
                continue
            u = r * width + col
            if state[u] == 1 and _dominates_row(cn, u, x, k):
                return u
    stack_n[0] = 0
    sp = 1
    while sp > 0:
        sp -= 1
        node = stack_n[sp]
        skip = False
        for c in range(k + 1):  # column k (g + h) prunes too: rounding is monotone
            if omin[node, c] > cn[x, c]:
                skip = True
                break
        if skip:
            continue
        left = links[node, 0]
        if left < 0:
            for r in range(rect[node, 0], rect[node, 1]):
                for col in range(rect[node, 2], rect[node, 3]):
                    u = r * width + col
                    if state[u] == 1 and _dominates_row(cn, u, x, k):
                        return u
            continue
        stack_n[sp] = links[node, 1]
        stack_n[sp + 1] = left
        sp += 2
    return -1


@njit(cache=True)
def _dominated_front(x: int, cn: np.ndarray, infront: np.ndarray, fmax: np.ndarray, rect: np.ndarray,
                     links: np.ndarray, width: int, k: int, stack_n: np.ndarray, out: np.ndarray) -> int:
    """Front cells dominated by ``x``, written to ``out``; returns their number (subtrees whose
    upper corner is below ``x`` in some criterion cannot hold one)."""
    count = 0
    stack_n[0] = 0
    sp = 1
    while sp > 0:
        sp -= 1
        node = stack_n[sp]
        skip = False
        for c in range(k + 1):  # column k (g + h) prunes too: rounding is monotone
            if fmax[node, c] < cn[x, c]:
                skip = True
                break
        if skip:
            continue
        left = links[node, 0]
        if left < 0:
            for r in range(rect[node, 0], rect[node, 1]):
                for col in range(rect[node, 2], rect[node, 3]):
                    u = r * width + col
                    if infront[u] == 1 and _dominates_row(cn, x, u, k):
                        out[count] = u
                        count += 1
            continue
        stack_n[sp] = links[node, 1]
        stack_n[sp + 1] = left
        sp += 2
    return count


@njit(cache=True, inline="always")
def _link(y: int, w: int, wl: np.ndarray) -> None:
    """Make ``w`` the witness of ``y``: ``wl[v] = (witness, head, next, prev)`` (doubly linked)."""
    wl[y, 0] = w
    h = wl[w, 1]
    wl[y, 2] = h
    wl[y, 3] = -1
    if h >= 0:
        wl[h, 3] = y
    wl[w, 1] = y


@njit(cache=True, inline="always")
def _unlink(y: int, wl: np.ndarray) -> None:
    """Take ``y`` out of its witness's list (if it has one)."""
    w = wl[y, 0]
    if w < 0:
        return
    p = wl[y, 3]
    nx = wl[y, 2]
    if p >= 0:
        wl[p, 2] = nx
    else:
        wl[w, 1] = nx
    if nx >= 0:
        wl[nx, 3] = p
    wl[y, 0] = -1


@njit(cache=True, inline="always")
def _lex_less(cn: np.ndarray, a: int, b: int, k: int) -> bool:
    """Criteria of ``a`` lexicographically before those of ``b`` (a dominator always is)."""
    for c in range(k):
        if cn[a, c] != cn[b, c]:
            return cn[a, c] < cn[b, c]
    return False


@njit(cache=True)
def _leave(q: int, keep_front: bool, cn: np.ndarray, state: np.ndarray, infront: np.ndarray,
           wl: np.ndarray, omin: np.ndarray, omax: np.ndarray, fmin: np.ndarray, fmax: np.ndarray,
           rect: np.ndarray, links: np.ndarray, leaf_of: np.ndarray, width: int, k: int,
           stack_n: np.ndarray, stack_b: np.ndarray, out: np.ndarray) -> None:
    """Open cell ``q`` leaves the open list (``state[q]`` becomes 0; the caller sets the final state).

    ``astar-norm`` keeps the open list's bounds; the front rules keep only the front's. The cells
    ``q`` witnessed are re-checked in lexicographic order of their criteria, each against the
    front: a cell dominated by some open cell is dominated by a front cell, and a witnessed cell
    that belongs to the new front and dominates another comes before it in that order, so it
    is already on the front when the other is checked. None of them can dominate a cell already
    on the front (``q`` would dominate it too).
    """
    state[q] = 0
    if not keep_front:
        _agg_remove(q, state, cn, omin, omax, rect, links, leaf_of, width, stack_b[128:144])
        return
    if infront[q] == 1:
        infront[q] = 0
        _agg_remove(q, infront, cn, fmin, fmax, rect, links, leaf_of, width, stack_b[128:144])
    else:
        _unlink(q, wl)
    cnt = 0
    y = wl[q, 1]
    wl[q, 1] = -1
    while y >= 0:  # collect, insertion-sorted lexicographically (the lists are short)
        nx = wl[y, 2]
        wl[y, 0] = -1
        i = cnt
        while i > 0 and _lex_less(cn, y, out[i - 1], k):
            out[i] = out[i - 1]
            i -= 1
        out[i] = y
        cnt += 1
        y = nx
    for i in range(cnt):
        y = out[i]
        d = _find_dominator(y, cn, infront, fmin, rect, links, width, k, stack_n)
        if d >= 0:
            _link(y, d, wl)
        else:
            infront[y] = 1
            _agg_add(y, cn, fmin, fmax, links, leaf_of)


@njit(cache=True)
def _enter(x: int, keep_front: bool, cn: np.ndarray, state: np.ndarray, infront: np.ndarray,
           wl: np.ndarray, omin: np.ndarray, omax: np.ndarray, fmin: np.ndarray, fmax: np.ndarray,
           rect: np.ndarray, links: np.ndarray, leaf_of: np.ndarray, width: int, k: int,
           stack_n: np.ndarray, stack_b: np.ndarray, out: np.ndarray) -> None:
    """Cell ``x`` (criteria set, not open) enters the open list, and the front unless a front
    cell dominates it; the front cells it dominates leave the front with ``x`` as witness."""
    state[x] = 1
    if not keep_front:
        _agg_add(x, cn, omin, omax, links, leaf_of)
        return
    d = _find_dominator(x, cn, infront, fmin, rect, links, width, k, stack_n)
    if d >= 0:
        _link(x, d, wl)
        return
    cnt = _dominated_front(x, cn, infront, fmax, rect, links, width, k, stack_n, out)
    for i in range(cnt):
        f = out[i]
        infront[f] = 0
        _agg_remove(f, infront, cn, fmin, fmax, rect, links, leaf_of, width, stack_b[128:144])
        _link(f, x, wl)
    infront[x] = 1
    _agg_add(x, cn, fmin, fmax, links, leaf_of)
