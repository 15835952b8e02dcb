"""``rover run`` end to end on a small map: table, rover.run/1 JSON on stdout and in the log
folder, partial JSON on Ctrl-C, bad input as exit 2; and the calibration fit on synthetic data."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from helpers import interrupt_episode_on_call

from planner.objectives import path_metrics
from planner.rover import MARS_GRAVITY_MPS2, RoverParams
from sim import cli
from sim.physics.calibrate import CaseResult, calibrated_rover, calibration_cases, fit, path_regressors


@pytest.fixture
def small_map(tmp_path):  # noqa: ANN001, ANN201
    rng = np.random.default_rng(5)
    occ = np.zeros((6, 8), dtype=bool)
    occ[2, 2:5] = True
    elev = rng.random((6, 8)) * 0.2
    path = tmp_path / "small.npz"
    np.savez(path, occupancy=occ, elevation=elev, cell_size_m=1.0, start=np.array([0, 0]),
             goal=np.array([4, 7]))
    return path


def _run(argv: list[str], capsys) -> tuple[int, str, str]:  # noqa: ANN001
    code = cli.main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def _run_json(small_map, logs, capsys, jobs: str) -> tuple[dict, str]:  # noqa: ANN001
    code, out, err = _run(["run", str(small_map), "-a", "astar", "-a", "astar-po", "-a", "astar-norm",
                           "--json", "--log-dir", str(logs), "--no-log", "--sun-azimuth", "90",
                           "--jobs", jobs], capsys)
    assert code == 0, err
    return json.loads(out), err


def test_rover_run_json_and_log(small_map, tmp_path, capsys) -> None:  # noqa: ANN001
    logs = tmp_path / "logs"
    doc, err = _run_json(small_map, logs, capsys, "1")
    assert doc["schema"] == "rover.run/1"
    for key in ("scenario", "grid", "gravity_mps2", "sun", "episodes", "recording"):
        assert key in doc
    assert doc["sun"] == {"azimuth_deg": 90.0, "elevation_deg": 30.0}
    assert doc["complete"] is True
    assert [e["algorithm"] for e in doc["episodes"]] == ["astar", "astar-po", "astar-norm"]
    for e in doc["episodes"]:
        assert e["outcome"] == "reached", e["reason"]
        assert set(e["planned"]) >= {"length_m", "energy_j", "solar_incidence"}
        assert set(e["simulated"]) >= {"distance_m", "energy_j", "electrical_energy_j", "solar_incidence",
                                       "duration_s", "max_cross_track_m", "rock_contacts"}
        assert "recording" in e
        assert e["simulated"]["distance_m"] == pytest.approx(e["planned"]["length_m"], rel=0.1)
    files = list(logs.glob("*.json"))
    assert len(files) == 1
    assert json.loads(files[0].read_text())["episodes"] == doc["episodes"]
    assert "planned vs simulated" in err  # the table goes to stderr with --json
    # the same numbers when the episodes run in worker processes (two distinct paths here)
    assert len({json.dumps(e["cells"]) for e in doc["episodes"]}) == 2
    doc2, _ = _run_json(small_map, tmp_path / "logs2", capsys, "2")
    assert doc2["episodes"] == doc["episodes"]


def test_rover_run_interrupted_keeps_partial_json(small_map, tmp_path, capsys, monkeypatch) -> None:  # noqa: ANN001
    interrupt_episode_on_call(monkeypatch, 2)
    logs = tmp_path / "logs"
    code, _, _ = _run(["run", str(small_map), "-a", "astar", "-a", "astar-norm", "--log-dir", str(logs),
                       "--no-log", "--jobs", "1"], capsys)
    assert code == 130
    doc = json.loads(next(logs.glob("*.json")).read_text())
    assert doc["complete"] is False
    assert len(doc["episodes"]) == 1


def test_rover_run_bad_input_exit_2(small_map, tmp_path, capsys) -> None:  # noqa: ANN001
    bad = tmp_path / "rover.xml"
    bad.write_text("<mujoco><worldbody>")
    code, _, err = _run(["run", str(small_map), "--model", str(bad), "--log-dir", str(tmp_path)], capsys)
    assert code == 2
    assert "not a valid MuJoCo model" in err and "Traceback" not in err
    code, _, err = _run(["run", str(small_map), "--model", str(tmp_path / "none.xml")], capsys)
    assert code == 2 and "does not exist" in err
    code, _, err = _run(["run", str(small_map), "-a", "nope"], capsys)
    assert code == 2 and "unknown algorithm" in err


def test_fit_recovers_known_coefficients() -> None:
    base = RoverParams.default()
    truth = RoverParams.from_mapping({"crr": 0.12, "drive_efficiency": 0.55, "turn_energy_j_per_rad": 40.0},
                                     base=base)
    cases = calibration_cases(gravities=(MARS_GRAVITY_MPS2,), mixed=0, rover=base)
    results = []
    for c in cases:
        sc = c.scenario
        e = path_metrics(c.cells, sc.costmap, truth, sc.sun, sc.gravity_mps2).energy_j
        length, climb, psi, monotone = path_regressors(c.cells, sc.costmap.elevation_m, 1.0)
        results.append(CaseResult(c.name, sc.gravity_mps2, "reached", length, climb, psi, e, e, 1.0, monotone))
    f = fit(results, cases, base)
    assert f.params["crr"] == pytest.approx(0.12, rel=1e-3)
    assert f.params["drive_efficiency"] == pytest.approx(0.55, rel=1e-3)
    assert f.params["turn_energy_j_per_rad"] == pytest.approx(40.0, rel=1e-3)
    assert f.max_abs_residual < 1e-3


def test_calibrated_rover_keeps_explicit_coefficients() -> None:
    default = RoverParams.default()
    custom = dataclasses.replace(default, crr=0.3)
    assert calibrated_rover(custom, 9.80665) is custom
    earth = calibrated_rover(default, 9.80665)
    assert earth.mass_kg == default.mass_kg and earth.max_slope_deg == default.max_slope_deg
