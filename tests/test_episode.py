"""Episodes in MuJoCo: energy on flat ground and on a slope against the physics and the planner,
incidence against the analytic value, a rock corridor, a start on a 60 degree slope, determinism."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from planner.objectives import path_metrics
from planner.rover import DESIGN_FILE, MARS_GRAVITY_MPS2, RoverParams
from planner.scenarios import Scenario, from_arrays
from planner.sun import Sun
from sim.physics import meters
from sim.physics.episode import EpisodeConfig, run_episode
from sim.physics.trace import OUTCOMES

SUN = Sun(70.0, 30.0)
#: Physical rolling resistance of the wheel contacts in models/rover.xml (the design value).
CRR_PHYSICAL = json.loads(DESIGN_FILE.read_text())["crr"]
#: Tolerance of simulated wheel work vs the analytic m g (crr d + dz): start-up, suspension and
#: wheel slip under traction (measured: +6 % on flat ground, +10 % on a 12 degree slope).
PHYSICS_REL_TOL = 0.15
#: The calibrated planner's prediction on the calibration terrains (residuals <= 6.5 %).
PLANNER_REL_TOL = 0.10


def _scenario(elev: np.ndarray, occ: np.ndarray | None = None, gravity: float = MARS_GRAVITY_MPS2) -> Scenario:
    occ = np.zeros(elev.shape, dtype=bool) if occ is None else occ
    return from_arrays("t", occ, elev, 1.0, start=(1, 1), goal=(1, 2), sun=SUN, gravity_mps2=gravity,
                       slope_limit=False)


def _east(n: int, row: int = 1) -> np.ndarray:
    return np.array([(row, c) for c in range(1, n + 2)])


@pytest.fixture(scope="module")
def flat():
    sc = _scenario(np.zeros((3, 12)))
    cells = _east(9)
    return sc, cells, run_episode(sc, cells)


def test_flat_energy_per_metre(flat) -> None:  # noqa: ANN001
    sc, cells, tr = flat
    assert tr.outcome == "reached", tr.reason
    p = sc.rover
    assert tr.distance_m == pytest.approx(9.0, abs=0.15)
    per_m = tr.energy_j / tr.distance_m
    assert per_m == pytest.approx(p.mass_kg * sc.gravity_mps2 * CRR_PHYSICAL, rel=PHYSICS_REL_TOL)
    planned = path_metrics(cells, sc.costmap, RoverParams.default(), sc.sun, sc.gravity_mps2).energy_j
    assert planned == pytest.approx(tr.electrical_energy_j, rel=PLANNER_REL_TOL)
    # the electrical meter adds drive losses on top of the mechanical work
    assert tr.electrical_energy_j > tr.energy_j


def test_flat_incidence_is_analytic(flat) -> None:  # noqa: ANN001
    sc, _, tr = flat
    t = math.radians(sc.rover.panel_tilt_deg)
    expect = max(0.0, float(np.array([-math.sin(t), 0.0, math.cos(t)]) @ SUN.direction))  # heading east
    assert tr.solar_incidence == pytest.approx(expect, abs=0.01)
    assert tr.solar_incidence_distance == pytest.approx(expect, abs=0.01)
    planned = path_metrics(_east(9), sc.costmap, sc.rover, sc.sun, sc.gravity_mps2).solar_incidence
    assert planned == pytest.approx(expect, abs=1e-9)


def test_series_have_one_row_per_step(flat) -> None:  # noqa: ANN001
    _, _, tr = flat
    n = tr.steps
    assert n > 100
    for key, arr in tr.series.items():
        assert len(arr) == n, key
    assert np.all(np.diff(tr.series["time_s"]) > 0)
    assert np.all(np.diff(tr.series["energy_j"]) >= 0)
    assert tr.series["quat_xyzw"].shape == (n, 4)
    assert tr.series["planned_energy_j"][-1] == pytest.approx(
        path_metrics(_east(9), *_flat_args(flat)).energy_j, rel=0.02)
    assert tr.outcome in OUTCOMES


def _flat_args(flat):  # noqa: ANN001, ANN202
    sc = flat[0]
    return sc.costmap, sc.rover, sc.sun, sc.gravity_mps2


def test_constant_slope_climb_energy() -> None:
    slope = math.radians(12.0)
    elev = np.tile(np.arange(12) * math.tan(slope), (3, 1))
    sc = _scenario(elev)
    cells = _east(9)
    tr = run_episode(sc, cells)
    assert tr.outcome == "reached", tr.reason
    p = sc.rover
    dz = 9 * math.tan(slope)
    work = p.mass_kg * sc.gravity_mps2 * (CRR_PHYSICAL * 9.0 + dz)
    assert tr.energy_j == pytest.approx(work, rel=PHYSICS_REL_TOL)
    planned = path_metrics(cells, sc.costmap, RoverParams.default(), sc.sun, sc.gravity_mps2).energy_j
    assert planned == pytest.approx(tr.electrical_energy_j, rel=PLANNER_REL_TOL)


def _corridor() -> tuple[Scenario, np.ndarray]:
    """An L-shaped one-cell corridor between rocks: east along row 1, then north along col 6."""
    occ = np.ones((8, 9), dtype=bool)
    occ[1, 1:7] = False
    occ[1:7, 6] = False
    cells = np.array([(1, c) for c in range(1, 7)] + [(r, 6) for r in range(2, 7)])
    sc = from_arrays("corridor", occ, np.zeros(occ.shape), 1.0, start=(1, 1), goal=(6, 6), sun=SUN,
                     gravity_mps2=MARS_GRAVITY_MPS2, slope_limit=False)
    return sc, cells


def test_rock_corridor_reached_without_contact_and_deterministic() -> None:
    sc, cells = _corridor()
    a = run_episode(sc, cells, "test", 0)
    assert a.outcome == "reached", a.reason
    assert a.rock_contacts == 0
    assert a.max_cross_track_m < 0.2
    assert a.max_tilt_deg < 5.0
    b = run_episode(sc, cells, "test", 0)
    assert (a.outcome, a.energy_j, a.electrical_energy_j, a.distance_m, a.duration_s) == \
        (b.outcome, b.energy_j, b.electrical_energy_j, b.distance_m, b.duration_s)
    np.testing.assert_array_equal(a.series["position_m"], b.series["position_m"])


def test_rock_contact_is_counted() -> None:
    occ = np.zeros((3, 8), dtype=bool)
    occ[1, 5] = True  # a rock on the path the rover is told to drive
    sc = from_arrays("blocked", occ, np.zeros(occ.shape), 1.0, start=(1, 1), goal=(1, 4), sun=SUN,
                     gravity_mps2=MARS_GRAVITY_MPS2, slope_limit=False)
    cfg = EpisodeConfig(stuck_window_s=4.0, timeout_slack_s=20.0)
    tr = run_episode(sc, _east(5), config=cfg)
    assert tr.rock_contacts >= 1
    assert tr.outcome in ("stuck", "timeout", "tipped")


def test_start_on_a_60_degree_slope_is_an_outcome_not_an_exception() -> None:
    elev = np.tile(np.arange(9) * math.tan(math.radians(60.0)), (7, 1))
    sc = _scenario(elev)
    cells = np.array([(r, 4) for r in range(1, 6)])  # along the contour: sideways on the slope
    tr = run_episode(sc, cells, config=EpisodeConfig(stuck_window_s=5.0, timeout_slack_s=20.0))
    assert tr.outcome in ("tipped", "stuck")  # the issue: tipped or stuck, reported, not raised
    assert tr.reason
    assert json.dumps(tr.summary(), allow_nan=False)


def test_meters() -> None:
    motor = meters.MotorModel(gear_efficiency=0.8, copper_w_per_nm2=0.5)
    tau = np.array([[1.0, -1.0, 2.0, 0.0]])
    omega = np.array([[2.0, 2.0, 1.0, 3.0]])
    # motoring: 2/0.8 + 0.5 and 2/0.8 + 2; braking wheel and idle wheel draw nothing
    assert motor.electrical_power_w(tau, omega)[0] == pytest.approx(2.5 + 0.5 + 2.5 + 2.0)
    assert meters.motoring_power_w(tau, omega)[0] == pytest.approx(4.0)
    np.testing.assert_allclose(meters.cumulative_energy_j(np.array([1.0, 1.0, 3.0]), 0.5), [0, 0.5, 1.5])
    poly = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    np.testing.assert_allclose(meters.cross_track_m(np.array([[1.0, 0.3], [2.5, 1.0], [-1.0, 0.0]]), poly),
                               [0.3, 0.5, 1.0])
    q = np.array([[1.0, 0.0, 0.0, 0.0], [math.cos(0.25), math.sin(0.25), 0.0, 0.0]])
    np.testing.assert_allclose(meters.tilt_deg(q), [0.0, math.degrees(0.5)], atol=1e-9)


def test_diverging_simulation_is_unstable_outcome(tmp_path, monkeypatch) -> None:  # noqa: ANN001
    from sim.physics.episode import simulate
    from sim.physics.scene import build_scene

    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working folder
    sc = _scenario(np.zeros((3, 8)))
    scene = build_scene(sc, _east(4), timestep_s=0.01)
    scene.model.dof_damping[6:] = -1e4  # energy-injecting joints: the state blows up
    tr = simulate(scene, sc)
    assert tr.outcome == "unstable"
    assert "MuJoCo warning" in tr.reason or "NaN" in tr.reason
    assert json.dumps(tr.summary(), allow_nan=False)
