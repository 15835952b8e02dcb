"""Driving a ground truth that is not the map: hidden rocks in MuJoCo, sensing and replanning."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from planner.scenarios import Scenario, from_arrays
from sim.physics.episode import EpisodeConfig, run_episode
from sim.physics.navigator import NavigationConfig
from sim.world.truth import GroundTruth, WorldParams, build_ground_truth, resolve_world

ROWS, COLS = 7, 12
START, GOAL = (3, 0), (3, COLS - 1)


def flat(gravity: float = 3.721) -> Scenario:
    occ = np.zeros((ROWS, COLS), dtype=bool)
    return from_arrays("flat", occ, np.zeros((ROWS, COLS)), 1.0, start=START, goal=GOAL, slope_limit=False,
                       gravity_mps2=gravity)


def world(sc: Scenario, rocks: list[tuple[float, float, float, float]]) -> GroundTruth:
    """A flat, exact ground truth of ``sc`` with the given rocks ``(x, y, diameter, height)``."""
    exact = WorldParams(model="rough", dem_error_rms_m=0.0, roughness_rms_m=0.0, rock_k=0.0)
    return build_ground_truth(sc, exact).with_rocks(rocks)


STRAIGHT = np.array([(3, c) for c in range(COLS)])


def test_hazard_under_the_belly_stops_the_rover_with_a_reason() -> None:
    sc = flat()
    truth = world(sc, [(5.5, 3.5, 0.3, 0.15)])  # on the centre line, taller than the 0.1 m clearance
    trace = run_episode(sc, STRAIGHT, "astar", 0, EpisodeConfig(), truth=truth)
    assert trace.outcome != "reached"
    assert trace.extras["hazard_contacts"] > 0
    assert "hidden hazard rocks" in trace.reason


def test_drivable_rock_under_a_wheel_is_driven_over() -> None:
    sc = flat()
    truth = world(sc, [(5.5, 3.5 + 0.22, 0.16, 0.08)])  # under the left wheels, lower than the wheel radius
    assert not truth.rocks.hazard.any()
    trace = run_episode(sc, STRAIGHT, "astar", 0, EpisodeConfig(), truth=truth)
    assert trace.outcome == "reached"
    assert trace.extras["drivable_contacts"] > 0 and trace.extras["hazard_contacts"] == 0
    assert trace.max_tilt_deg > 3.0  # the wheel really climbed it


def test_replanning_goes_round_a_hidden_hazard_that_blind_driving_hits() -> None:
    sc = flat()
    truth = world(sc, [(6.5, 3.5, 0.4, 0.2)])  # a hidden hazard in the middle of the straight path
    nav = NavigationConfig("astar")
    blind = run_episode(sc, STRAIGHT, "astar", 0, EpisodeConfig(), truth=truth,
                        navigation=dataclasses.replace(nav, replan=False))
    assert blind.outcome != "reached" or blind.extras["hazard_contacts"] > 0
    assert blind.extras["replans"] == 0 and blind.extras["cells_sensed"] > 0
    seeing = run_episode(sc, STRAIGHT, "astar", 0, EpisodeConfig(), truth=truth, navigation=nav)
    assert seeing.outcome == "reached", seeing.reason
    assert seeing.extras["hazard_contacts"] == 0
    assert seeing.extras["replans"] >= 1
    executed = {tuple(c) for c in seeing.extras["executed_cells"]}
    assert (3, 6) not in executed  # the rock's cell was never entered
    assert seeing.extras["executed_cells"][0] == list(START) and seeing.extras["executed_cells"][-1] == list(GOAL)
    plans = seeing.extras["plans"]
    assert plans[0]["time_s"] == 0.0 and all(p["time_s"] > 0 for p in plans[1:])
    assert all(p["cells"][-1] == list(GOAL) for p in plans)


def test_a_wall_of_hazards_ends_the_drive_blocked_with_the_planners_reason() -> None:
    sc = flat()
    truth = world(sc, [(6.5, r + 0.5, 0.5, 0.25) for r in range(ROWS)])  # across the whole map
    trace = run_episode(sc, STRAIGHT, "astar", 0, EpisodeConfig(), truth=truth, navigation=NavigationConfig("astar"))
    assert trace.outcome == "blocked"
    assert "unreachable" in trace.reason
    assert trace.extras["hazard_contacts"] == 0


def test_same_world_same_drive() -> None:
    sc = flat()
    truth = world(sc, [(6.5, 3.5, 0.4, 0.2), (8.5, 2.5, 0.3, 0.15)])
    runs = [run_episode(sc, STRAIGHT, "astar-po", 0, EpisodeConfig(), truth=truth,
                        navigation=NavigationConfig("astar-po")) for _ in range(2)]
    a, b = (json.dumps({k: v for k, v in r.extras.items() if k != "replan_time_s"}, sort_keys=True) for r in runs)
    assert a == b
    assert [p["time_s"] for p in runs[0].extras["plans"]] == [p["time_s"] for p in runs[1].extras["plans"]]
    np.testing.assert_array_equal(runs[0].series["position_m"], runs[1].series["position_m"])


def test_resolve_world_takes_the_scenario_table_under_the_command_line() -> None:
    sc = dataclasses.replace(flat(), world={"model": "rough", "seed": 4, "rock_k": 0.01})
    params, seed = resolve_world(sc)
    assert params is not None and params.rock_k == 0.01 and seed == 4
    assert resolve_world(sc, model="map") == (None, 4)
    assert resolve_world(sc, seed=9)[1] == 9
    assert resolve_world(flat()) == (None, 0)  # no table: the map is the world
    from planner.errors import InputError

    with pytest.raises(InputError, match="rock_k"):
        resolve_world(dataclasses.replace(flat(), world={"model": "rough", "rock_k": 0.9}))


def test_rough_world_adds_its_fields_and_map_world_adds_none(tmp_path) -> None:  # noqa: ANN001
    from sim.cli import main

    def run(*extra: str) -> dict:
        code = main(["run", "paper-sim:3", "-a", "astar", "--no-log", "--log-dir", str(tmp_path), *extra])
        assert code in (0, 1)
        return json.loads(max(tmp_path.glob("*.json"), key=lambda p: p.stat().st_mtime_ns).read_text())

    plain = run()
    mapped = run("--world", "map")
    strip = {"time_s", "log_json", "command"}

    def clean(d: object) -> object:
        if isinstance(d, dict):
            return {k: clean(v) for k, v in d.items() if k not in strip}
        return [clean(v) for v in d] if isinstance(d, list) else d

    assert clean(plain) == clean(mapped)
    assert "world" not in mapped and "hazard_contacts" not in mapped["episodes"][0]
    rough = run("--world", "rough", "--world-seed", "1", "--no-replan")
    assert rough["world"]["model"] == "rough" and rough["world"]["seed"] == 1
    assert rough["world"]["hidden_rocks"] > 0
    ep = rough["episodes"][0]
    for key in ("hazard_contacts", "drivable_contacts", "true_cost", "replans", "cells_sensed", "executed_cells",
                "plans", "omniscient"):
        assert key in ep
    split = ep["errors"]["energy_rel_map"] + ep["errors"]["energy_rel_model"]
    assert math.isclose(split, ep["errors"]["energy_rel"], rel_tol=1e-9, abs_tol=1e-12)
    omni = ep["omniscient"]
    if omni["found"]:
        assert omni["cells"][0] == rough["grid"]["start"] and omni["cells"][-1] == rough["grid"]["goal"]
        assert omni["length_m"] > 0 and len(omni["cells"]) >= 2
    else:
        assert omni["reason"] and omni["cells"] == []


def test_a_detour_off_the_built_rocks_rebuilds_the_scene_and_the_rover_carries_on(monkeypatch) -> None:  # noqa: ANN001
    import sim.physics.episode as episode

    calls: list[int] = []
    real = episode.build_scene

    def counting(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(episode, "build_scene", counting)
    sc = flat()
    truth = world(sc, [(6.5, 3.5, 0.4, 0.2)])
    # rocks only on the path's own cells: the detour round the hidden hazard needs a new scene
    trace = run_episode(sc, STRAIGHT, "astar", 0, EpisodeConfig(rock_margin_cells=0), truth=truth,
                        navigation=NavigationConfig("astar"))
    assert len(calls) >= 2 and trace.extras["replans"] >= 1
    assert trace.outcome == "reached", trace.reason
    step = np.linalg.norm(np.diff(trace.series["position_m"], axis=0), axis=1)
    assert step.max() < 0.05  # the state carried over to the new scene: no jump


def test_recording_shows_the_truth_the_belief_the_hits_and_each_replan(tmp_path, tmp_home) -> None:  # noqa: ANN001
    from rerun.chunk import RrdReader

    from sim.recording.rrdfile import verify_rrd
    from sim.recording.session import RunRecording

    sc = flat()
    truth = world(sc, [(6.5, 3.5, 0.4, 0.2), (9.5, 1.5, 0.16, 0.08)])
    trace = run_episode(sc, STRAIGHT, "astar", 0, EpisodeConfig(), truth=truth, navigation=NavigationConfig("astar"))
    assert trace.extras["replans"] >= 1
    path = tmp_path / "drive.rrd"
    with RunRecording(path, scenario=sc, algorithms=["astar"]) as rec:
        rec.log_truth(truth)
        rec.log_episode(0, trace)
    assert verify_rrd(path) is None
    entities = {c.entity_path.lstrip("/") for c in RrdReader(path).stream()}
    for expected in ("world/truth/terrain", "world/truth/rocks/hazard", "world/truth/rocks/drivable",
                     "world/belief/astar-0/blocked", "world/belief/astar-0/free", "world/sensor/astar-0",
                     "world/plan/astar/0/replan/1"):
        assert expected in entities, expected
