"""Ground truth (sim.world.truth) and the mast range sensor with its belief map (sim.world.sensing)."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from scipy.spatial import cKDTree

from planner.errors import InputError
from planner.grid import world_to_cell
from planner.rover import RoverParams
from planner.scenarios import MARS_RELIEF_M, from_arrays, mars
from sim.physics.scene import hfield_vertices
from sim.world.belief import BeliefMap
from sim.world.mjrays import mujoco_ray_distances, ray_model
from sim.world.sensing import GROUND, ROCK, RangeSensor, scan
from sim.world.truth import (
    ROVER_XML,
    GroundTruth,
    WorldParams,
    build_ground_truth,
    cumulative_area_fraction,
    dem_error_field,
    drivable_step_limit_m,
    hazard_cells,
    hazard_rocks_per_100m2,
    rock_area_fraction,
    rock_cells,
    roughness_field,
    sample_rock_diameters,
    truth_elevation_cells,
)


@pytest.fixture(scope="module")
def small_mars():  # noqa: ANN201
    """A 30x30 Mars-like map (relief scaled with the size so slopes stay Mars-like)."""
    return mars(shape=(30, 30), relief_m=MARS_RELIEF_M * 0.3, seed=1)


@pytest.fixture(scope="module")
def mars_100():  # noqa: ANN201
    """The ``mars`` scenario (100x100 cells of 1 m)."""
    return mars()


def flat_world(rocks: list[tuple[float, float, float, float]], n: int = 12) -> tuple[GroundTruth, object]:
    """A level ``n x n`` map of 1 m cells at z = 0 (model ``map``) holding the given rocks.

    Each rock is ``(x, y, diameter, height)``, centred on the ground.
    """
    sc = from_arrays("flat", np.zeros((n, n), dtype=bool), np.zeros((n, n)), 1.0)
    return build_ground_truth(sc, WorldParams(model="map"), seed=0).with_rocks(rocks), sc


# --- ground truth -----------------------------------------------------------------------------


def test_same_seed_is_bit_identical_and_seeds_differ(small_mars) -> None:  # noqa: ANN001
    a = build_ground_truth(small_mars, WorldParams.mars(), seed=7)
    b = build_ground_truth(small_mars, WorldParams.mars(), seed=7)
    c = build_ground_truth(small_mars, WorldParams.mars(), seed=8)
    assert np.array_equal(a.height_m, b.height_m)
    assert np.array_equal(a.rocks.as_array(), b.rocks.as_array())
    assert np.array_equal(a.rocks.hazard, b.rocks.hazard)
    assert not np.array_equal(a.height_m, c.height_m)
    assert not np.array_equal(a.dem_error_m, c.dem_error_m)
    assert not np.array_equal(a.roughness_m, c.roughness_m)
    assert len(a.rocks) != len(c.rocks) or not np.array_equal(a.rocks.as_array(), c.rocks.as_array())


def test_fine_grid_layout_matches_the_scene_and_the_map_model(small_mars) -> None:  # noqa: ANN001
    t = build_ground_truth(small_mars, WorldParams.mars(), seed=0)
    assert t.upsample == 4 and t.spacing_m == 0.25
    assert t.height_m.shape == (121, 121)
    assert np.allclose(t.orbital_m, hfield_vertices(small_mars.costmap.elevation_m, 1.0, 4), atol=1e-12)
    assert np.allclose(t.height_m, t.orbital_m + t.dem_error_m + t.roughness_m)
    flat = build_ground_truth(small_mars, WorldParams(model="map"), seed=0)
    assert len(flat.rocks) == 0 and not flat.dem_error_m.any()
    # On the map model the truth at cell centres is the planner's elevation, exactly.
    assert np.allclose(truth_elevation_cells(flat), small_mars.costmap.elevation_m, atol=1e-12)
    # The rough truth differs from the map by the DEM error (0.25 m RMS) plus roughness.
    diff = truth_elevation_cells(t) - small_mars.costmap.elevation_m
    assert 0.1 < float(np.sqrt(np.mean(diff**2))) < 0.5
    # A vertex spacing that does not divide the cell is rounded down to one that does.
    t3 = build_ground_truth(small_mars, WorldParams.mars(vertex_spacing_m=0.22), seed=0)
    assert t3.upsample == 5 and math.isclose(t3.spacing_m, 0.2)


def test_height_at_bilinear_and_triangles() -> None:
    sc = from_arrays("flat", np.zeros((2, 2), dtype=bool), np.zeros((2, 2)), 1.0)
    t = build_ground_truth(sc, WorldParams(model="map", vertex_spacing_m=0.25), seed=0)
    z = np.zeros_like(t.height_m)
    z[0, 0] = 1.0
    t = dataclasses.replace(t, height_m=z)
    pts = np.array([[0.1875, 0.0625], [0.0625, 0.1875], [0.1875, 0.1875], [0.0, 0.0], [-1.0, -1.0]])
    # MuJoCo's triangles split a square along the diagonal [i, j] -> [i+1, j+1].
    assert np.allclose(t.height_at(pts, method="triangles"), [0.25, 0.25, 0.25, 1.0, 1.0])
    assert np.allclose(t.height_at(pts), [0.1875, 0.1875, 0.0625, 1.0, 1.0])


def test_drivable_step_limit_from_wheel_radius_and_chassis_clearance() -> None:
    rover = RoverParams.default()
    model = mujoco.MjModel.from_xml_path(str(ROVER_XML))
    chassis = model.geom("chassis")
    wheel = model.geom("wheel_fl")
    axle_z = float(model.body("carrier_fl").pos[2])
    clearance = rover.wheel_radius_m + float(chassis.pos[2] - chassis.size[2]) - axle_z
    assert math.isclose(float(wheel.size[0]), rover.wheel_radius_m)
    assert math.isclose(drivable_step_limit_m(rover), min(rover.wheel_radius_m, clearance))
    assert math.isclose(drivable_step_limit_m(rover), 0.1)


@pytest.mark.parametrize("bad, words", [
    ({"dem_error_rms_m": -0.1}, "dem_error_rms_m"),
    ({"roughness_rms_m": -0.01}, "roughness_rms_m"),
    ({"rock_k": 0.31}, "rock_k"),
    ({"rock_k": -0.01}, "rock_k"),
    ({"vertex_spacing_m": 0.3}, "vertex_spacing_m"),
    ({"dem_error_corr_m": 0.0}, "dem_error_corr_m"),
    ({"min_rock_diameter_m": float("nan")}, "min_rock_diameter_m"),
    ({"max_rock_diameter_m": 0.05}, "max_rock_diameter_m"),
    ({"model": "moon"}, "model"),
])
def test_world_params_are_validated(bad: dict, words: str) -> None:
    with pytest.raises(InputError, match=words) as err:
        WorldParams.mars(**bad)
    assert "\n" not in str(err.value)


def test_bad_seed_and_endpoint(small_mars) -> None:  # noqa: ANN001
    with pytest.raises(InputError, match="seed"):
        build_ground_truth(small_mars, seed=-1)
    with pytest.raises(InputError, match="start"):
        build_ground_truth(small_mars, start=(30, 0))


def test_dem_error_rms_is_exact_and_correlation_length_matches_the_kernel() -> None:
    """Gaussian covariance exp(-r^2/L^2): autocorrelation e^-1 at lag L and e^-0.25 at L/2.

    Mean over 4 seeds of the x and y autocorrelations on a 100 m map (20 correlation lengths a
    side); tolerance 0.08 at lag L, 0.05 at L/2 (the sample spread is ~0.04 per field; de-meaning
    on a finite map biases it down by ~0.02).
    """
    lag_l, lag_half = [], []
    for s in range(4):
        f = dem_error_field(np.random.default_rng(s), (401, 401), 0.25, 0.25, 5.0)
        assert math.isclose(float(np.sqrt(np.mean(f**2))), 0.25, rel_tol=1e-12)
        var = float(np.mean(f**2))
        for lag, out in ((20, lag_l), (10, lag_half)):
            out.append(float(np.mean(f[:, :-lag] * f[:, lag:])) / var)
            out.append(float(np.mean(f[:-lag] * f[lag:])) / var)
    assert abs(np.mean(lag_l) - math.exp(-1)) < 0.08
    assert abs(np.mean(lag_half) - math.exp(-0.25)) < 0.05
    r = roughness_field(np.random.default_rng(0), (401, 401), 0.25, 0.02, 0.8, 1.0)
    assert math.isclose(float(np.sqrt(np.mean(r**2))), 0.02, rel_tol=1e-12)


@pytest.mark.parametrize("k", [0.02, 0.05, 0.1])
def test_rock_size_frequency_matches_golombek_rapp(k: float) -> None:
    """Cumulative area fraction of rocks >= D over 200,000 m^2: within 10 % of F_k(D) - F_k(D_max)."""
    area = 2.0e5
    d = sample_rock_diameters(np.random.default_rng(1), k, 0.1, 1.0, area)
    assert np.all(np.diff(d) <= 0) and d.min() >= 0.1 and d.max() <= 1.0
    for dd in (0.1, 0.2, 0.3, 0.5):
        sample = float(np.sum(math.pi * d[d >= dd] ** 2 / 4)) / area
        model = float(cumulative_area_fraction(k, dd) - cumulative_area_fraction(k, 1.0))
        assert abs(sample / model - 1) < 0.10, (dd, sample, model)


def test_placed_rocks_follow_the_model_and_design_numbers(mars_100) -> None:  # noqa: ANN001
    """DESIGN.md section 8: k = 0.05 gives 240 rocks of D >= 0.2 m per 1000 m^2 and 1.9 % of the ground."""
    t = build_ground_truth(mars_100, WorldParams.mars(rock_k=0.05), seed=2)
    model = float(cumulative_area_fraction(0.05, 0.2) - cumulative_area_fraction(0.05, 1.0))
    assert abs(rock_area_fraction(t, 0.2) / model - 1) < 0.15
    assert abs(hazard_rocks_per_100m2(t) - 24.0) < 0.15 * 24.0
    assert t.rocks_dropped < 0.01 * len(t.rocks)
    assert np.array_equal(t.rocks.hazard, t.rocks.height_m > t.step_limit_m)
    assert np.allclose(t.rocks.height_m, 0.5 * t.rocks.diameter_m)


def test_hidden_rocks_avoid_map_rocks_endpoints_and_each_other(small_mars) -> None:  # noqa: ANN001
    t = build_ground_truth(small_mars, WorldParams.mars(rock_k=0.1), seed=3)
    assert len(t.rocks) > 500
    covered = rock_cells(t, hazard_only=False)
    assert not (covered & t.obstacle).any()
    assert not covered[t.start] and not covered[t.goal]
    rk = t.rocks
    r = rk.diameter_m / 2
    assert np.all(rk.x_m - r >= 0) and np.all(rk.x_m + r <= 30) and np.all(rk.y_m - r >= 0)
    pairs = np.array(sorted(cKDTree(np.c_[rk.x_m, rk.y_m]).query_pairs(2 * r.max())))
    gap = np.hypot(rk.x_m[pairs[:, 0]] - rk.x_m[pairs[:, 1]], rk.y_m[pairs[:, 0]] - rk.y_m[pairs[:, 1]])
    assert np.all(gap >= r[pairs[:, 0]] + r[pairs[:, 1]])
    # Rocks stand on the true ground.
    assert np.allclose(rk.z_m, t.height_at(np.c_[rk.x_m, rk.y_m]))


def test_hazard_cells_are_the_cells_a_rover_on_their_centre_would_touch() -> None:
    # half width 0.22 + 0.05 = 0.27 m: a rock blocks its own cell and the cells whose centre is
    # within D/2 + 0.27 m; one that only clips four cells' corners blocks the cell of its centre
    t, _ = flat_world([(3.0, 3.0, 0.4, 0.2), (6.5, 6.5, 0.4, 0.2), (9.5, 2.5, 0.18, 0.09), (5.5, 9.9, 0.9, 0.45)])
    assert math.isclose(t.rover_half_width_m, 0.27)
    haz = hazard_cells(t)
    assert set(map(tuple, np.argwhere(haz))) == {(3, 3), (6, 6), (9, 5), (10, 5)}
    assert rock_cells(t, hazard_only=False)[2, 9]  # the drivable rock is a rock, not a hazard
    assert not hazard_cells(t, clearance_m=0.0)[10, 5]  # without the rover's width: reach 0.45 m < 0.6 m


# --- sensing ----------------------------------------------------------------------------------


def test_rock_in_front_is_seen_in_its_cell_at_the_right_range() -> None:
    t, _ = flat_world([(5.5, 6.5, 0.6, 0.3)])
    # A level ray at 0.15 m meets the ellipsoid at x = 5.5 - 0.3 sqrt(1 - 0.5^2).
    res = scan(t, (2.5, 6.5), 0.0, mast_z=0.15, directions=np.array([[1.0, 0.0, 0.0]]))
    assert res.kind[0] == ROCK and res.rock_index[0] == 0
    assert math.isclose(res.distance_m[0], 3.0 - 0.3 * math.sqrt(0.75), abs_tol=1e-6)
    assert tuple(world_to_cell(res.points[0, :2], 1.0)) == (6, 5)
    full = scan(t, (2.5, 6.5), 0.0)
    on_rock = full.points[full.kind == ROCK]
    assert len(on_rock) > 10
    assert set(map(tuple, world_to_cell(on_rock[:, :2], 1.0))) == {(6, 5)}
    ground = full.points[full.kind == GROUND]
    assert np.allclose(ground[:, 2], 0.0, atol=1e-6)
    assert np.all(np.hypot(full.points[full.hit, 0] - 2.5, full.points[full.hit, 1] - 6.5) <= 5.0 + 1e-9)


def test_occluded_cell_is_not_seen_and_belief_blocks_the_rock() -> None:
    t, sc = flat_world([(4.5, 6.5, 2.0, 0.8)])  # taller than the 0.55 m mast
    belief = BeliefMap.from_scenario(sc)
    up = belief.integrate(scan(t, (1.5, 6.5), 0.0))
    assert belief.seen[6, 2] and not belief.blocked[6, 2]  # flat cell in front: seen free
    assert belief.step_m[6, 2] < 0.02
    # The rock's front face (x from 3.5 m) is in cell (6, 3); its top, above the mast, is not seen.
    assert belief.blocked[6, 3] and (6, 3) in set(map(tuple, up.newly_blocked))
    assert hazard_cells(t)[6, 3] and hazard_cells(t)[6, 4]
    for cell in ((6, 5), (6, 6)):  # behind the rock, within range: occluded
        assert not belief.seen[cell] and len(belief.hits_in(cell)) == 0
    # Unseen cells keep the orbital values.
    assert not belief.blocked[6, 6] and belief.elevation_m[6, 6] == sc.costmap.elevation_m[6, 6]


def test_belief_blocks_a_hazard_rock_and_keeps_a_drivable_one_free() -> None:
    t, sc = flat_world([(4.5, 6.5, 0.5, 0.25), (4.5, 3.5, 0.12, 0.06)])
    belief = BeliefMap.from_scenario(sc)
    up = belief.integrate(scan(t, (1.5, 5.0), 0.0))
    assert belief.blocked[6, 4] and belief.step_m[6, 4] > 0.15
    assert belief.seen[3, 4] and not belief.blocked[3, 4] and belief.step_m[3, 4] < 0.1
    assert {tuple(c) for c in up.newly_blocked} == {(6, 4)}
    assert up.changed and len(up.newly_freed) == 0
    again = belief.integrate(scan(t, (1.5, 5.0), 0.0))
    assert not again.changed


def test_belief_frees_a_cell_the_orbital_map_thought_too_steep() -> None:
    elev = np.zeros((12, 12))
    elev[6, 4] = 3.0  # an orbital artefact: its neighbours are steeper than 25 deg on the map
    orbital = from_arrays("spike", np.zeros((12, 12), dtype=bool), elev, 1.0)
    assert not orbital.costmap.passable[6, 3]
    t, _ = flat_world([])
    belief = BeliefMap.from_scenario(orbital)
    up = belief.integrate(scan(t, (1.5, 6.5), 0.0))
    assert (6, 3) in set(map(tuple, up.newly_freed))
    assert belief.slope_deg[6, 3] < 1.0 and abs(belief.elevation_m[6, 3]) < 1e-6


def test_numba_march_matches_mujoco_multiray() -> None:
    """Same heightfield and rock ellipsoids: hit flags agree and distances within 1 cm on every ray."""
    sc = mars(shape=(12, 12), relief_m=MARS_RELIEF_M * 0.12)
    t = build_ground_truth(sc, WorldParams.mars(rock_k=0.1), seed=4)
    sensor = RangeSensor(n_azimuth=60, n_elevation=30)  # 1,800 rays
    pose = np.array([6.3, 6.1])
    res = scan(t, pose, 0.6, sensor=sensor)
    model, rock_of_geom = ray_model(t, pose, sensor.range_m)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    dist, gid = mujoco_ray_distances(model, data, res.origin, res.directions, sensor.range_m)
    assert np.mean((dist >= 0) == res.hit) >= 0.995
    both = (dist >= 0) & res.hit
    assert both.sum() > 1000 and (res.kind == ROCK).sum() > 20
    assert np.max(np.abs(dist[both] - res.distance_m[both])) < 0.01
    same = both & (res.kind == ROCK)
    assert np.mean(rock_of_geom[gid[same]] == res.rock_index[same]) >= 0.99


def test_scan_is_deterministic_and_validated(small_mars) -> None:  # noqa: ANN001
    t = build_ground_truth(small_mars, WorldParams.mars(), seed=0)
    a = scan(t, (15.2, 14.8), 1.0)
    b = scan(t, (15.2, 14.8), 1.0)
    assert np.array_equal(a.points, b.points) and a.directions.shape == (RangeSensor().n_rays, 3)
    with pytest.raises(InputError, match="range_m"):
        RangeSensor(range_m=-1.0)
    with pytest.raises(InputError, match="attitude"):
        scan(t, (15.2, 14.8), 1.0, attitude="level")
