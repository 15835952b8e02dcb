"""The MuJoCo scene: heightfield orientation and heights, rocks where the costmap has them, the
rover placed at the start facing the first move, gravity and bad input."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from planner.errors import InputError
from planner.grid import cell_to_world
from planner.rover import MARS_GRAVITY_MPS2
from planner.scenarios import from_arrays
from sim.physics.episode import run_episode
from sim.physics.rocks import near_path
from sim.physics.scene import build_scene, elevation_at, hfield_vertices


def _ground_z(m: mujoco.MjModel, x: float, y: float, top: float = 50.0) -> float:
    """Height of the first static geom below (x, y), by a vertical ray."""
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    geomid = np.zeros(1, dtype=np.int32)
    dist = mujoco.mj_ray(m, d, np.array([x, y, top]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
    assert dist >= 0
    return top - dist


def _bump_scenario(bump: tuple[int, int], height: float = 0.5, shape: tuple[int, int] = (6, 9)):
    elev = np.zeros(shape)
    elev[bump] = height
    return from_arrays("bump", np.zeros(shape, dtype=bool), elev, slope_limit=False)


def test_hfield_heights_match_costmap_cell_centres() -> None:
    sc = _bump_scenario((1, 6))  # row 1 (south), col 6 (east): asymmetric on purpose
    scene = build_scene(sc, np.array([(4, 1)]))
    for cell, expect in (((1, 6), 0.5), ((6 - 1 - 1, 6), 0.0), ((1, 9 - 1 - 6), 0.0), ((4, 4), 0.0)):
        x, y = cell_to_world(np.array(cell), 1.0)
        assert _ground_z(scene.model, x, y) == pytest.approx(expect, abs=1e-3), cell


def test_rover_meets_the_bump_where_the_planner_put_it() -> None:
    sc = _bump_scenario((2, 5), height=0.15, shape=(5, 10))
    cells = np.array([(2, c) for c in range(1, 9)])
    trace = run_episode(sc, cells)
    assert trace.outcome == "reached"
    pos = trace.series["position_m"]
    x_peak = pos[np.argmax(pos[:, 2]), 0]
    assert x_peak == pytest.approx(5.5, abs=0.3)  # cell (2, 5) centre is x = 5.5 m
    assert abs(pos[:, 1] - 2.5).max() < 0.15  # and the rover stayed on row 2 (y = 2.5 m)


def test_elevation_interpolation_and_vertices() -> None:
    rng = np.random.default_rng(3)
    elev = rng.random((4, 5))
    centres = cell_to_world(np.argwhere(np.ones((4, 5), dtype=bool)), 2.0)
    np.testing.assert_allclose(elevation_at(elev, 2.0, centres), elev.ravel())
    v = hfield_vertices(elev, 2.0, upsample=2)
    assert v.shape == (9, 11)
    np.testing.assert_allclose(v[1::2, 1::2], elev)  # odd vertices are the cell centres
    np.testing.assert_allclose(v[0, 0], elev[0, 0])  # corners clamp to the edge cells


def rock_cells_near(occ: np.ndarray, cells: np.ndarray, margin: int | None) -> np.ndarray:
    """The obstacle cells the scene builds rocks on (see ``build_scene``)."""
    return np.argwhere(occ & near_path(occ.shape, cells, margin))


def test_rocks_near_path_and_all_rocks() -> None:
    occ = np.zeros((10, 10), dtype=bool)
    occ[2, 3] = occ[9, 9] = occ[5, 0] = True
    cells = np.array([(0, c) for c in range(6)])
    near = {tuple(c) for c in rock_cells_near(occ, cells, 3)}
    assert near == {(2, 3)}
    assert len(rock_cells_near(occ, cells, None)) == 3
    assert len(rock_cells_near(occ, cells, 0)) == 0
    assert {tuple(c) for c in rock_cells_near(occ, cells, 2)} == {(2, 3)}
    assert len(rock_cells_near(occ, cells, 1)) == 0
    sc = from_arrays("rocks", occ, np.zeros((10, 10)), start=(0, 0), goal=(0, 5), slope_limit=False)
    scene = build_scene(sc, cells, rock_margin_cells=None)
    m = scene.model
    rocks = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "rocks")
    xy = {(round(float(m.geom_pos[g][0]), 3), round(float(m.geom_pos[g][1]), 3))
          for g in range(m.ngeom) if m.geom_bodyid[g] == rocks}
    assert xy == {(3.5, 2.5), (9.5, 9.5), (0.5, 5.5)}
    # a rock rises above the terrain of its cell
    assert _ground_z(m, 3.5, 2.5) > 0.3


def test_rover_placed_at_start_facing_first_move_and_gravity() -> None:
    sc = _bump_scenario((0, 0), height=0.0)
    cells = np.array([(2, 2), (3, 3), (4, 4)])
    scene = build_scene(sc, cells)
    np.testing.assert_allclose(scene.start_xyz[:2], [2.5, 2.5])
    assert scene.start_yaw_rad == pytest.approx(math.pi / 4)
    assert scene.model.opt.gravity[2] == pytest.approx(-sc.gravity_mps2)
    mars_like = from_arrays("m", np.zeros((3, 3), dtype=bool), np.zeros((3, 3)),
                            gravity_mps2=MARS_GRAVITY_MPS2, slope_limit=False)
    assert build_scene(mars_like, np.array([(1, 1)])).model.opt.gravity[2] == pytest.approx(-3.721)


def test_path_off_the_map_is_input_error() -> None:
    sc = _bump_scenario((0, 0), height=0.0)
    with pytest.raises(InputError, match="leaves"):
        build_scene(sc, np.array([(0, 0), (0, -1)]))
    with pytest.raises(InputError, match="empty"):
        build_scene(sc, np.zeros((0, 2), dtype=int))
