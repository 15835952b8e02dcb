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
