"""The scale benchmark's helpers: the goal map is the issue's, the growth fit is a log-log slope."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.bench_scale import exponent, goal_map


def test_goal_map_is_the_issues() -> None:
    sc = goal_map(50)
    o = np.random.default_rng(1).random((50, 50)) < 0.2
    o[0, 0] = o[-1, -1] = False
    assert np.array_equal(sc.costmap.obstacle, o) and sc.start == (0, 0) and sc.goal == (49, 49)
    x = np.arange(50.0)
    assert sc.costmap.elevation_m[3, :] == pytest.approx(2 * np.sin(x / 37) + 1.5 * np.cos(3 / 53))
    assert sc.costmap.cell_size_m == 1.0


def test_exponent_is_the_log_log_slope() -> None:
    cells = [1e4, 6.25e4, 2.5e5, 1e6]
    assert exponent(cells, [3 * c**1.5 for c in cells]) == pytest.approx(1.5)


def test_interleaved_times_the_planners_search_beside_astar() -> None:
    from benchmarks.bench_scale import interleaved
    from planner.astar_po import MODE_NORM
    from planner.plan import plan, prepare

    gp = prepare(goal_map(40), corner_cutting=False)
    whole = plan(gp, "astar-norm")
    r = interleaved(gp, MODE_NORM, None, slice_s=1e-4)
    assert r["outcome"] == "found" and r["expansions"] == whole.expansions
    assert r["astar_runs"] >= 1 and r["astar_s_per_expansion"] > 0
    big = prepare(goal_map(100), corner_cutting=False)
    stopped = interleaved(big, MODE_NORM, 1e-9)  # one slice of 1,000 expansions, then the limit
    assert stopped["outcome"] == "stopped" and stopped["astar_runs"] == 1 and stopped["expansions"] == 1000
