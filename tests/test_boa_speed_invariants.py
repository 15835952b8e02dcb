"""What the speed work on BOA* must not change: the compiled kernel expands labels in exactly the
order of a plain heap over ``(f1, f2, id)`` (the held label is invisible), its arrays grow and stop
at the label bound as before, the solutions' costs it returns are the path costs summed from the
start, the fused ``front_on_graph`` gives the numbers of the separate steps, and the backward
Dijkstra gives the exact (bit-identical) cost-to-goal of a textbook one."""

from __future__ import annotations

import heapq

import numpy as np
import pytest
from helpers import random_scenario

import planner.mosearch as mosearch
from planner.backward_kernel import backward_dijkstra, reverse_moves, reverse_moves_max, reverse_table
from planner.bare_front import front_on_graph
from planner.boa_kernel import boa_kernel
from planner.label_heap import STATUS_OK, STATUS_TOO_MANY
from planner.plan import prepare
from planner.readonly import readonly


def _graph(rows: int, cols: int, seed: int, scale: float | None = None) -> tuple:
    """Successor table, (length, climb) costs, heuristics, tolerances, start and goal of a random map."""
    problem = prepare(random_scenario(rows, cols, seed, obstacle_fraction=0.15, relief_m=4.0, sun=None))
    succ = np.ascontiguousarray(problem.tables.succ, dtype=np.int32)
    costs = [np.array(problem.tables.objective(n), dtype=float) for n in ("length", "climb")]
    if scale is not None:  # integer costs with many ties
        costs = [np.rint(c * scale) for c in costs]
    for c in costs:
        c[succ < 0] = 0.0
    heur = mosearch.backward_heuristics(succ, costs, problem.goal_index)
    tol = mosearch.tolerances(costs, succ, (rows, cols))
    return succ, costs, heur, tol, problem.start_index, problem.goal_index


def _chain(length: int) -> tuple:
    """A chain of ``length`` steps, each two parallel moves costing (1, 2) and (2, 1): the front has
    ``length + 1`` cost vectors (more than the kernel's first solution array holds)."""
    n = length + 1
    succ = np.full((n, 8), -1, dtype=np.int32)
    succ[:-1, 0] = succ[:-1, 5] = np.arange(1, n)
    succ = readonly(succ)  # as the planner hands it over: one compiled kernel
    c1 = np.zeros((n, 8))
    c2 = np.zeros((n, 8))
    c1[:, 0], c2[:, 0], c1[:, 5], c2[:, 5] = 1.0, 2.0, 2.0, 1.0
    costs = [c1, c2]
    heur = mosearch.backward_heuristics(succ, costs, n - 1)
    return succ, costs, heur, mosearch.tolerances(costs, succ, (1, n)), 0, n - 1


def _reference_boa(succ, costs, heur, start, goal, tol2, max_labels):  # noqa: ANN001, ANN202
    """BOA* with ``heapq`` over ``(f1, f2, id)``: (status, solutions, cells, parents, expanded, peak)."""
    c1, c2 = costs
    h1, h2 = heur
    g2min = np.full(succ.shape[0], np.inf)
    st, par, g = [start], [-1], [(0.0, 0.0)]
    open_ = [(h1[start], h2[start], 0)]
    sols, expanded, peak = [], 0, 1
    while open_:
        f1, f2, lab = heapq.heappop(open_)
        s = st[lab]
        g1, g2 = g[lab]
        if g2 + tol2 >= g2min[s] or (sols and f2 + tol2 >= g2min[goal]):
            continue
        g2min[s] = g2
        expanded += 1
        if s == goal:
            sols.append(lab)
            continue
        for k in range(8):
            t = succ[s, k]
            if t < 0 or h1[t] == np.inf:
                continue
            ng2 = g2 + c2[s, k]
            if ng2 + tol2 >= g2min[t] or (sols and ng2 + h2[t] + tol2 >= g2min[goal]):
                continue
            if len(st) == max_labels:
                return STATUS_TOO_MANY, sols, st, par, expanded, peak
            ng1 = g1 + c1[s, k]
            st.append(int(t))
            par.append(lab)
            g.append((ng1, ng2))
            heapq.heappush(open_, (ng1 + h1[t], ng2 + h2[t], len(st) - 1))
            peak = max(peak, len(open_))
    return STATUS_OK, sols, st, par, expanded, peak


@pytest.mark.parametrize(("rows", "cols", "seed", "scale"), [(9, 11, 1, None), (14, 14, 2, 1000.0), (40, 40, 3, 1000.0),
                                                        (0, 100, 0, None)])
def test_kernel_expands_in_plain_heap_order(rows: int, cols: int, seed: int, scale: float | None) -> None:
    """Same labels, parents, solutions, expansions and open peak as the reference (the last two maps
    make the label, open-list and solution arrays grow)."""
    graph = _chain(cols) if rows == 0 else _graph(rows, cols, seed, scale)
    succ, costs, heur, tol, start, goal = graph
    ref = _reference_boa(succ, costs, heur, start, goal, tol[1], 10**9)
    out = boa_kernel(succ, costs[0], costs[1], heur[0], heur[1], start, goal, tol[1], 0.0, 10**9)
    status, sols, st, par, expanded, generated, peak, solg = out
    assert status == ref[0] == STATUS_OK
    assert list(sols) == ref[1] and list(st) == ref[2] and list(par) == ref[3]
    assert (expanded, generated, peak) == (ref[4], len(ref[2]), ref[5])
    if rows == 0:
        assert len(sols) == cols + 1 and sorted(solg[:, 0]) == list(range(cols, 2 * cols + 1))
    if rows == 40:
        assert generated > 1024 and peak > 1024


def test_kernel_stops_at_the_label_bound_like_the_reference() -> None:
    succ, costs, heur, tol, start, goal = _graph(40, 40, 3, 1000.0)
    full = boa_kernel(succ, costs[0], costs[1], heur[0], heur[1], start, goal, tol[1], 0.0, 10**9)
    for bound in (7, 1025, full[5] // 2 + 3):
        ref = _reference_boa(succ, costs, heur, start, goal, tol[1], bound)
        status, sols, st, par, expanded, generated, peak, _ = boa_kernel(
            succ, costs[0], costs[1], heur[0], heur[1], start, goal, tol[1], 0.0, bound)
        assert status == ref[0] == STATUS_TOO_MANY
        assert generated == bound and list(st) == ref[2] and list(sols) == ref[1]
        assert (expanded, peak) == (ref[4], ref[5])


def test_solution_costs_are_the_path_sums() -> None:
    succ, costs, heur, tol, start, goal = _graph(16, 15, 4)
    status, sols, st, par, _, _, _, solg = boa_kernel(succ, costs[0], costs[1], heur[0], heur[1], start, goal,
                                                      tol[1], 0.0, 10**9)
    assert status == STATUS_OK and len(sols) >= 2
    flat, offsets = mosearch._unwind(sols, st, par)
    for i in range(len(sols)):
        cells = flat[offsets[i] : offsets[i + 1]]
        sums = [0.0, 0.0]
        for a, b in zip(cells[:-1], cells[1:], strict=True):
            k = int(np.flatnonzero(succ[a] == b)[0])
            sums = [sums[0] + costs[0][a, k], sums[1] + costs[1][a, k]]
        assert list(solg[i]) == sums  # bit-identical: the same additions in the same order


@pytest.mark.parametrize("epsilon", [0.0, 0.05])
def test_fused_front_on_graph_matches_the_separate_steps(epsilon: float) -> None:
    succ, costs, heur, tol, start, goal = _graph(18, 17, 9)
    res = front_on_graph(succ, costs, start, goal, epsilon=epsilon, shape=(18, 17))
    assert len(res["vectors"]) >= 2
    status, sols, st, par, expanded, generated, peak, solg = boa_kernel(
        succ, costs[0], costs[1], heur[0], heur[1], start, goal, tol[1], epsilon, 10**9)
    assert np.array_equal(res["vectors"], solg)
    assert (res["expanded"], res["generated"], res["open_peak"]) == (expanded, generated, peak)
    biggest = reverse_moves_max(succ, costs[0], costs[1])[4:]
    assert biggest == tuple(np.abs(c[succ >= 0]).max() for c in costs)


def test_front_on_graph_unreachable_goal_is_empty() -> None:
    succ, costs, heur, tol, start, goal = _graph(8, 8, 6)
    cut = succ.copy()
    cut[cut == goal] = -1  # no move into the goal
    res = front_on_graph(cut, costs, start, goal, shape=(8, 8))
    assert res["vectors"].shape == (0, 2) and res["generated"] == 0


def _textbook_dijkstra(succ, cost, goal):  # noqa: ANN001, ANN202
    n = succ.shape[0]
    preds: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for s in range(n):
        for k in range(succ.shape[1]):
            if succ[s, k] >= 0:
                preds[succ[s, k]].append((s, k))
    dist = np.full(n, np.inf)
    dist[goal] = 0.0
    queue = [(0.0, goal)]
    while queue:
        d, u = heapq.heappop(queue)
        if d > dist[u]:
            continue
        for s, k in preds[u]:
            nd = d + cost[s, k]
            if nd < dist[s]:
                dist[s] = nd
                heapq.heappush(queue, (nd, s))
    return dist


@pytest.mark.parametrize("seed", [7, 8])
def test_backward_dijkstra_is_bit_identical_to_a_textbook_one(seed: int) -> None:
    succ, costs, heur, _, _, goal = _graph(13, 16, seed)
    zero = costs[1].copy()
    zero[:, ::2] = 0.0  # zero-cost moves as well
    ours = mosearch.backward_heuristics(succ, [costs[0], zero], goal)
    assert np.array_equal(ours[0], _textbook_dijkstra(succ, costs[0], goal))
    assert np.array_equal(ours[1], _textbook_dijkstra(succ, zero, goal))
    ptr, src, move = reverse_table(succ)
    assert ptr[-1] == np.count_nonzero(succ >= 0) and np.all(succ[src, move] >= 0)
    assert reverse_moves(succ)[3] == 8  # a grid: the fixed-width layout
    for c in (costs[0], zero):
        assert np.array_equal(backward_dijkstra(ptr, src, move, c, goal), _textbook_dijkstra(succ, c, goal))


def test_reverse_moves_falls_back_to_a_csr() -> None:
    """A state with more moves into it than the table has columns: the CSR layout, same distances."""
    rng = np.random.default_rng(3)
    n = 30
    succ = rng.integers(-1, n, size=(n, 3)).astype(np.int32)
    succ[:, 0] = 0  # every state moves into state 0
    succ = readonly(succ)
    cost = rng.random((n, 3))
    ptr, src, move, stride = reverse_moves(succ)
    assert stride == 0 and np.array_equal(ptr, reverse_table(succ)[0])
    assert np.array_equal(backward_dijkstra(ptr, src, move, cost, 0, stride), _textbook_dijkstra(succ, cost, 0))
    dist = mosearch.backward_heuristics(succ, [cost], 0)[0]
    assert np.array_equal(dist, _textbook_dijkstra(succ, cost, 0))
