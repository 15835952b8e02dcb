"""Costmap layers and their validation."""

from __future__ import annotations

import numpy as np
import pytest

from planner.costmap import MAX_ABS_ELEVATION_M, MAX_CELL_SIZE_M, Costmap, check_grid_size
from planner.errors import InputError


def test_slope_of_a_known_ramp() -> None:
    rows, cols = 6, 8
    elev = np.tile(np.arange(cols, dtype=float) * 0.5, (rows, 1))  # dz/dx = 0.5 per 1 m
    cm = Costmap(1.0, np.zeros((rows, cols)), elev, max_slope_deg=20.0)
    assert np.allclose(cm.slope_deg, np.degrees(np.arctan(0.5)))
    assert not cm.passable.any()  # 26.6 deg > 20 deg limit
    assert np.allclose(cm.normal[2, 3], np.array([-0.5, 0.0, 1.0]) / np.sqrt(1.25))
    assert cm.elevation_norm.min() == 0.0 and cm.elevation_norm.max() == 1.0


def test_obstacles_kept_apart_from_layers() -> None:
    occ = np.zeros((3, 3), dtype=bool)
    occ[1, 1] = True
    cm = Costmap(2.0, occ, np.zeros((3, 3)))
    assert cm.obstacle[1, 1] and not cm.passable[1, 1]
    assert cm.passable.sum() == 8
    assert cm.relief_m == 0.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"cell_size_m": -1.0}, "cell size must be a positive"),
        ({"cell_size_m": 0.0}, "cell size must be a positive"),
        ({"elevation_m": np.full((3, 3), np.nan)}, "NaN or infinite"),
        ({"elevation_m": np.zeros((3, 4))}, "different shapes"),
        ({"max_slope_deg": 95.0}, "slope limit"),
    ],
)
def test_bad_layers_raise(kwargs: dict, message: str) -> None:
    args = {"cell_size_m": 1.0, "obstacle": np.zeros((3, 3)), "elevation_m": np.zeros((3, 3))}
    args.update(kwargs)
    with pytest.raises(InputError, match=message):
        Costmap(**args)


def test_grid_too_large_for_memory() -> None:
    with pytest.raises(InputError, match="too large to plan in memory"):
        check_grid_size(10**6, 10**6)


def test_endpoint_checks() -> None:
    occ = np.zeros((3, 3), dtype=bool)
    occ[0, 2] = True
    cm = Costmap(1.0, occ, np.zeros((3, 3)))
    with pytest.raises(InputError, match=r"start \(0, 2\) is on an obstacle"):
        cm.check_endpoint("start", (0, 2))
    with pytest.raises(InputError, match="outside the 3x3 grid"):
        cm.check_endpoint("goal", (3, 0))


@pytest.mark.parametrize(("cell", "elev", "message"), [
    (1e307, 0.0, "cell size 1e+307 m is outside [0.001, 100000] m"),
    (1e-4, 0.0, "cell size 0.0001 m is outside"),
    (1.0, 1.7e308, "elevation 1.7e+308 m at cell (1, 2) is beyond +-100000 m (1 such cell(s))"),
    (1.0, -2e5, "elevation -200000 m at cell (1, 2) is beyond"),
])
def test_bounds_keep_derived_values_finite(cell: float, elev: float, message: str) -> None:
    e = np.zeros((3, 4))
    e[1, 2] = elev
    with pytest.raises(InputError) as err:
        Costmap(cell, np.zeros((3, 4), dtype=bool), e)
    assert message in str(err.value)
    edge = Costmap(MAX_CELL_SIZE_M, np.zeros((3, 4), dtype=bool), np.full((3, 4), MAX_ABS_ELEVATION_M))
    assert np.isfinite(edge.normal).all() and np.isfinite(edge.slope_deg).all()
