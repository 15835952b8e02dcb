"""Search invariants (hypothesis) and the paper's selection rules."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import random_scenario
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from planner.astar_po import (
    MODE_MATLAB,
    MODE_NORM,
    MODE_PO,
    kernel_inputs,
    paper_kernel,
    pareto_front,
    reference_kernel,
    select,
)
from planner.pareto import dominates
from planner.plan import SINGLE_PATH_ALGORITHMS, plan, prepare
from planner.scenarios import load_scenario

grids = st.tuples(st.integers(2, 12), st.integers(2, 12), st.integers(0, 10**6),
                  st.floats(0.0, 0.45), st.booleans())
FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def dijkstra_length(problem) -> float:  # noqa: ANN001
    succ = problem.tables.succ
    n = succ.shape[0]
    src = np.repeat(np.arange(n), 8)
    dst = succ.ravel()
    ok = dst >= 0
    graph = csr_matrix((problem.tables.length.ravel()[ok], (src[ok], dst[ok])), shape=(n, n))
    return float(dijkstra(graph, indices=problem.start_index)[problem.goal_index])


@FAST
@given(grids)
def test_astar_equals_dijkstra(params: tuple) -> None:
    rows, cols, seed, frac, corner = params
    problem = prepare(random_scenario(rows, cols, seed, frac), corner_cutting=corner)
    ref = dijkstra_length(problem)
    res = plan(problem, "astar")
    if np.isinf(ref):
        assert not res.found
    else:
        assert res.found
        assert res.paths[0].length_m == pytest.approx(ref, rel=1e-12, abs=1e-9)


@FAST
@given(grids, st.sampled_from(SINGLE_PATH_ALGORITHMS))
def test_path_invariants(params: tuple, algorithm: str) -> None:
    rows, cols, seed, frac, corner = params
    sc = random_scenario(rows, cols, seed, frac)
    problem = prepare(sc, corner_cutting=corner)
    res = plan(problem, algorithm)
    reachable = np.isfinite(dijkstra_length(problem))
    assert res.found == reachable
    if not res.found:
        return
    cells = np.array(res.paths[0].cells)
    assert tuple(cells[0]) == sc.start and tuple(cells[-1]) == sc.goal
    steps = np.diff(cells, axis=0)
    assert (np.abs(steps).max(axis=1) == 1).all()
    assert not sc.costmap.obstacle[cells[:, 0], cells[:, 1]].any()
    if not corner:
        diag = (steps != 0).all(axis=1)
        for (r, c), (dr, dc) in zip(cells[:-1][diag], steps[diag], strict=True):
            assert not sc.costmap.obstacle[r + dr, c] and not sc.costmap.obstacle[r, c + dc]
    # metrics recomputed here from the cells alone, independently of planner.objectives
    m = res.paths[0]
    assert m.steps == len(cells) - 1
    assert m.length_m == pytest.approx(float(np.hypot(steps[:, 0], steps[:, 1]).sum()))
    z = sc.costmap.elevation_m[cells[:, 0], cells[:, 1]]
    assert m.climb_m == pytest.approx(float(np.clip(np.diff(z), 0, None).sum()))
    norm = (z - sc.costmap.elevation_m.min()) / max(np.ptp(sc.costmap.elevation_m), 1e-300)
    assert m.mean_elevation == pytest.approx(float(norm.mean()) if np.ptp(sc.costmap.elevation_m) else 0.0)
    r = sc.rover
    work = r.mass_kg * sc.gravity_mps2 * (r.crr * np.hypot(steps[:, 0], steps[:, 1]) + np.diff(z))
    psi = np.arctan2(steps[:, 0], steps[:, 1])
    turns = np.abs((np.diff(psi) + np.pi) % (2 * np.pi) - np.pi)
    energy = np.clip(work, 0, None).sum() / r.drive_efficiency + r.turn_energy_j_per_rad * turns.sum()
    assert m.energy_j == pytest.approx(float(energy))
    assert m.max_slope_deg == pytest.approx(float(sc.costmap.slope_deg[cells[:, 0], cells[:, 1]].max()))


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 40), st.integers(2, 4), st.integers(0, 10**6))
def test_selected_node_is_on_the_front(m: int, k: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    crit = np.round(rng.random((m, k)) * 5) / 5  # coarse values: ties and duplicates happen
    order = rng.permutation(m)
    front = set(pareto_front(crit).tolist())
    for i in range(m):  # the front is exactly the non-dominated rows
        assert (i in front) == (not any(dominates(crit[j], crit[i]) for j in range(m)))
    for mode in (MODE_NORM, MODE_PO, MODE_MATLAB):
        assert select(crit, order, mode) in front


def test_norm_and_po_choose_differently() -> None:
    # A, B, C are on the front; D is dominated by A but stretches the whole list's range of
    # the second criterion, which changes the normalised sums.
    crit = np.array([[0.0, 1.0], [1.0, 0.0], [0.6, 0.3], [0.2, 100.0]])
    order = np.arange(4)
    assert select(crit, order, MODE_NORM) == 0  # A 0.01 < C 0.603 < B 1
    assert select(crit, order, MODE_PO) == 2  # over the front: C 0.9 < A 1 = B 1
    assert select(crit, order, MODE_MATLAB) == 0  # smallest g


@pytest.mark.parametrize("name", ["mars", "paper-sim:0", "paper-sim:47"])
def test_incremental_front_matches_recomputed(name: str) -> None:
    problem = prepare(load_scenario(name))
    args = kernel_inputs(problem)
    for mode in (MODE_NORM, MODE_PO, MODE_MATLAB):
        scratch = reference_kernel(*args, mode, False)  # front and normalisation from scratch
        for a in (reference_kernel(*args, mode, True), paper_kernel(*args, mode, problem.width)):
            assert np.array_equal(a[0], scratch[0]) and a[1] == scratch[1]


def test_paper_goal_test_at_generation_is_not_optimal_but_astar_is() -> None:
    # Over the paper's environments textbook A* is never longer than any paper variant, and the
    # paper's two selection rules are strictly longer on some (paper-sim:0 by 2.34 m, measured).
    longer = {a: 0 for a in ("astar-norm", "astar-po", "astar-po-matlab")}
    for k in range(0, 80, 7):
        problem = prepare(load_scenario(f"paper-sim:{k}"))
        best = plan(problem, "astar").paths[0].length_m
        for a in longer:
            length = plan(problem, a).paths[0].length_m
            assert length >= best - 1e-9
            longer[a] += length > best + 0.5
    assert longer["astar-norm"] >= 5 and longer["astar-po"] >= 5
    # the MATLAB code's rule is uniform-cost search: its goal test at generation costs nothing here
    assert longer["astar-po-matlab"] == 0


def test_start_equals_goal() -> None:
    sc = random_scenario(3, 3, 0, 0.0).with_endpoints(goal=(0, 0))
    for a in SINGLE_PATH_ALGORITHMS:
        res = plan(sc, a)
        assert res.found and res.paths[0].cells == ((0, 0),) and res.paths[0].length_m == 0.0
