"""Scenario generators and map files."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from planner.errors import InputError
from planner.scenarios import MARS_RELIEF_M, PAPER_SIM_RELIEF_M, load_scenario
from planner.terrain import free_cells_connected


@settings(deadline=None)  # the first example loads the compiled flood fill
@given(st.integers(1, 12), st.integers(1, 12), st.floats(0.0, 0.7), st.integers(0, 2**32 - 1))
def test_free_cells_connected_agrees_with_ndimage_label(rows: int, cols: int, rock: float, seed: int) -> None:
    """The flood fill answers what 4-connected labelling answers, for every pair of cells."""
    rng = np.random.default_rng(seed)
    free = rng.random((rows, cols)) >= rock
    labels, _ = ndimage.label(free)
    cells = [(r, c) for r in range(rows) for c in range(cols)]
    a = cells[rng.integers(len(cells))]
    for b in cells:
        want = bool(free[a] and free[b] and labels[a] == labels[b])
        assert free_cells_connected(free, a, b) is want, (a, b)


def test_free_cells_connected_is_four_connected() -> None:
    """A diagonal gap does not connect (the corner rule), a side step does; rocks at either end never."""
    free = np.array([[1, 0], [0, 1]], bool)
    assert not free_cells_connected(free, (0, 0), (1, 1))
    free[0, 1] = True
    assert free_cells_connected(free, (0, 0), (1, 1))
    assert free_cells_connected(free.astype(np.uint8), (1, 1), (0, 0))
    assert not free_cells_connected(free, (0, 0), (1, 0))
    assert not free_cells_connected(free, (1, 0), (1, 0))


@pytest.mark.parametrize("k", [0, 13, 41, 79])
def test_paper_sim_shape_and_rules(k: int) -> None:
    sc = load_scenario(f"paper-sim:{k}")
    cm = sc.costmap
    assert cm.shape == (18, 20)
    assert sc.start == (0, 0) and sc.goal == (17, 19)
    assert cm.obstacle.sum() == round(0.2 * 18 * 20)
    assert cm.elevation_norm[sc.start] == 0.0 and cm.elevation_norm[sc.goal] == 0.0
    assert cm.elevation_norm.min() == 0.0 and cm.elevation_norm.max() == pytest.approx(1.0)
    assert cm.relief_m == pytest.approx(PAPER_SIM_RELIEF_M)
    assert cm.max_slope_deg is None and not sc.solar_criterion
    assert free_cells_connected(cm.passable, sc.start, sc.goal)


def test_paper_sim_has_eight_terrains_of_ten_layouts() -> None:
    elev = [load_scenario(f"paper-sim:{k}").costmap.elevation_m for k in range(80)]
    occ = [load_scenario(f"paper-sim:{k}").costmap.obstacle for k in range(0, 10)]
    for t in range(8):
        for k in range(10 * t, 10 * t + 10):
            assert np.array_equal(elev[k], elev[10 * t])
    assert len({e.tobytes() for e in elev}) == 8
    assert len({o.tobytes() for o in occ}) == 10


def test_mars_case_study() -> None:
    sc = load_scenario("mars")
    cm = sc.costmap
    assert cm.shape == (100, 100) and cm.cell_size_m == 1.0
    assert cm.relief_m == pytest.approx(MARS_RELIEF_M)
    assert cm.obstacle.mean() == pytest.approx(0.3, abs=1e-3)
    assert sc.gravity_mps2 == 3.721 and sc.sun.azimuth_deg == 70.0
    assert cm.max_slope_deg == sc.rover.max_slope_deg
    assert free_cells_connected(cm.passable, sc.start, sc.goal)
    assert load_scenario("mars", sun_azimuth_deg=250.0).sun.azimuth_deg == 250.0


def test_determinism_per_seed() -> None:
    a, b, c = (load_scenario("mars", seed=s).costmap for s in (1, 1, 2))
    assert np.array_equal(a.obstacle, b.obstacle) and not np.array_equal(a.obstacle, c.obstacle)
    assert np.array_equal(a.elevation_m, c.elevation_m)  # the terrain is fixed; rocks move
    p, q = (load_scenario("paper-sim:5", seed=s).costmap for s in (0, 3))
    assert not np.array_equal(p.obstacle, q.obstacle)


def test_npz_map_round_trip(tmp_path) -> None:  # noqa: ANN001
    occ = np.zeros((5, 6), dtype=np.uint8)
    occ[2, 1:5] = 1
    elev = np.linspace(0, 1, 30).reshape(5, 6)
    path = tmp_path / "m.npz"
    np.savez(path, occupancy=occ, elevation=elev, cell_size_m=0.5, start=[0, 0], goal=[4, 5])
    sc = load_scenario(str(path))
    assert sc.costmap.cell_size_m == 0.5 and sc.goal == (4, 5)
    assert sc.sun is None and sc.gravity_mps2 == pytest.approx(9.80665)


def test_toml_scenario(tmp_path) -> None:  # noqa: ANN001
    np.savez(tmp_path / "m.npz", occupancy=np.zeros((4, 4)), elevation=np.zeros((4, 4)))
    (tmp_path / "s.toml").write_text(
        'name = "flat"\nmap = "m.npz"\ngravity_mps2 = 3.721\ngoal = [2, 3]\n'
        "[sun]\nazimuth_deg = 250\n[rover]\nmass_kg = 30\n"
    )
    sc = load_scenario(str(tmp_path / "s.toml"))
    assert sc.name == "flat" and sc.goal == (2, 3) and sc.rover.mass_kg == 30
    assert sc.sun.azimuth_deg == 250 and sc.gravity_mps2 == 3.721
    (tmp_path / "g.toml").write_text('generator = "paper-sim"\nindex = 4\nseed = 2\n')
    assert load_scenario(str(tmp_path / "g.toml")).costmap.shape == (18, 20)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("x = [", "not valid TOML"),
        ('generator = "moon"', "unknown generator"),
        ('map = "m.npz"\n[rover]\nwheels = 6', "unknown rover parameter"),
        ("colour = 1", "unknown key"),
    ],
)
def test_bad_toml(tmp_path, content: str, message: str) -> None:  # noqa: ANN001
    np.savez(tmp_path / "m.npz", occupancy=np.zeros((4, 4)), elevation=np.zeros((4, 4)))
    (tmp_path / "s.toml").write_text(content)
    with pytest.raises(InputError, match=message):
        load_scenario(str(tmp_path / "s.toml"))


def test_rover_coefficients_follow_the_scenario_gravity() -> None:
    import json

    from planner.rover import CALIBRATION_FILE, RoverParams

    fits = json.loads(CALIBRATION_FILE.read_text())["by_gravity"]
    earth = next(f for f in fits.values() if abs(f["gravity_mps2"] - 9.80665) < 1e-6)["params"]
    mars_fit = next(f for f in fits.values() if abs(f["gravity_mps2"] - 3.721) < 1e-6)["params"]
    paper = load_scenario("paper-sim:0").rover
    mars = load_scenario("mars").rover
    assert paper.turn_energy_j_per_rad == pytest.approx(earth["turn_energy_j_per_rad"])
    assert mars.turn_energy_j_per_rad == pytest.approx(mars_fit["turn_energy_j_per_rad"])
    assert RoverParams.default(9.0).crr == pytest.approx(earth["crr"])  # nearest calibrated gravity
