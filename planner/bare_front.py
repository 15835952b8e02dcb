"""The Pareto search of :mod:`planner.mosearch` on a bare graph (a successor table and per-move cost
tables, no scenario), with the bytes its kernel arrays take: for benchmarks against other
implementations (``benchmarks/bench_boa_c.py``) and memory measurements."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import njit

from planner import mosearch
from planner.backward_kernel import backward_dijkstra, reverse_moves_max
from planner.boa_kernel import boa_kernel
from planner.errors import FrontTooLarge
from planner.label_heap import BOA_ROW, STATUS_OK
from planner.readonly import readonly


def front_on_graph(succ: np.ndarray, costs: Sequence[np.ndarray], start: int, goal: int,
                   epsilon: float = 0.0, max_labels: int | None = None,
                   shape: tuple[int, int] | None = None) -> dict[str, Any]:
    """The search of :func:`search` on a bare graph (``succ`` and per-move cost tables, no scenario):
    heuristics, then BOA* (two objectives) or LTMOA*; for benchmarks against other implementations.

    Returns a dict: ``vectors`` (cost vector of each solution label, in the order found),
    ``expanded``, ``generated``, ``open_peak`` and ``kernel_bytes`` (the bytes of the label and
    open-list arrays at their peak, :func:`kernel_bytes`). ``shape`` is the grid's, for the
    tolerances (default: a square grid of ``len(succ)`` cells). With two objectives everything
    after the argument checks is one compiled call (:func:`_boa_front`), and the cost vectors are
    the kernel's ``(g1, g2)`` of each solution label (the path's move costs summed from the start).
    """
    mosearch._warm()
    succ = readonly(succ, np.int32)
    costs = [readonly(c, np.float64) for c in costs]
    boa = len(costs) == 2
    if max_labels is None:
        max_labels = mosearch.default_max_labels(len(costs), boa)
    side = int(np.ceil(np.sqrt(succ.shape[0])))
    rows, cols = shape or (side, side)
    if boa:  # one compiled call: tolerances, heuristics, BOA* and the solutions' costs
        status, solg, expanded, generated, peak = _boa_front(succ, costs[0], costs[1], int(start), int(goal),
                                                             rows + cols, float(epsilon), int(max_labels))
        if status == mosearch.STATUS_TOO_MANY:
            raise FrontTooLarge(f"the Pareto search passed its bound of {int(max_labels):,} labels")
        return {"vectors": solg, "expanded": int(expanded), "generated": int(generated), "open_peak": int(peak),
                "kernel_bytes": kernel_bytes(int(generated), int(peak), 2)}
    tol = mosearch.tolerances(costs, succ, (rows, cols))
    heur = mosearch.backward_heuristics(succ, costs, goal)
    status, sols, st, par, expanded, generated, peak = mosearch.run_kernel(succ, costs, heur, start, goal, tol,
                                                                 float(epsilon), max_labels, boa)
    if status == mosearch.STATUS_TOO_MANY:
        raise FrontTooLarge(f"the Pareto search passed its bound of {int(max_labels):,} labels")
    vectors = np.zeros((len(sols), len(costs)))
    if len(sols):
        flat, offsets = mosearch._unwind(sols, st, par)
        a, b = flat[:-1], flat[1:]
        moves = np.argmax(succ[a] == b[:, None], axis=1)
        path = np.searchsorted(offsets, np.arange(len(a)), side="right") - 1  # path of each pair
        inside = np.arange(len(a)) < offsets[path + 1] - 1  # pairs that are a move of one path
        for j, c in enumerate(costs):
            vectors[:, j] = np.bincount(path[inside], c[a[inside], moves[inside]], minlength=len(sols))
    return {"vectors": vectors, "expanded": int(expanded), "generated": int(generated), "open_peak": int(peak),
            "kernel_bytes": kernel_bytes(int(generated), int(peak), len(costs))}


@njit(cache=True)
def _boa_front(succ, c1, c2, start, goal, span, eps, max_labels):  # noqa: ANN001, ANN202
    """:func:`planner.mosearch.tolerances`, :func:`planner.mosearch.backward_heuristics` and
    :func:`planner.boa_kernel.boa_kernel` in one compiled call (same arithmetic, so the same
    numbers); ``span`` is rows + cols. Returns (status, solution costs, expanded, generated, peak)."""
    ptr, src, move, stride, _, biggest = reverse_moves_max(succ, c1, c2)
    tol2 = mosearch.REL_TOL * max(1.0, biggest * span)
    h1 = backward_dijkstra(ptr, src, move, c1, goal, stride)
    if h1[start] == np.inf:
        return STATUS_OK, np.zeros((0, 2)), 0, 0, 0
    h2 = backward_dijkstra(ptr, src, move, c2, goal, stride)
    status, _, _, _, expanded, generated, peak, solg = boa_kernel(succ, c1, c2, h1, h2, start, goal, tol2, eps,
                                                                  max_labels)
    return status, solg, expanded, generated, peak


def kernel_bytes(generated: int, open_peak: int, d: int) -> int:
    """Peak bytes of BOA*'s label and open-list arrays after ``generated`` labels with at most
    ``open_peak`` open: both grow by doubling, and the last doubling held the old array and its
    copy (16 bytes for each of the ``cap / 2`` labels then, i.e. 8 x the final capacity)."""
    cap = 1 << max(10, int(generated - 1).bit_length())
    rows = 1 << max(10, int(open_peak).bit_length())
    return 8 * cap + 8 * BOA_ROW * rows
