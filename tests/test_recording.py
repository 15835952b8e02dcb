"""Tests of the rerun recording (``sim/recording.py``) and ``rover view`` (``sim/cmd_view.py``).

Recordings are written from a small scenario (``paper-sim:0``) and synthetic episode traces, read
back with ``rerun.chunk.RrdReader`` and checked with ``rerun rrd verify``.
"""

from __future__ import annotations

import dataclasses
import logging
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planner.errors import InputError
from planner.grid import cell_to_world
from planner.objectives import PathMetrics
from planner.plan import PlanResult
from planner.scenarios import Scenario, paper_sim
from sim.cli import main as cli_main
from sim.cli import view as cmd_view
from sim.physics.trace import EpisodeTrace
from sim.recording.rrdfile import recording_path, verify_rrd
from sim.recording.series import episode_name
from sim.recording.session import RunRecording, check_rerun_enabled
from sim.recording.world import terrain_mesh

ALGORITHMS = ["astar", "pareto"]
SERIES_ENTITIES = (
    "plots/power/{e}", "plots/mechanical_energy/{e}", "plots/energy/{e}/electrical",
    "plots/energy/{e}/planned", "plots/incidence/{e}/simulated", "plots/incidence/{e}/planned",
    "plots/speed/{e}", "plots/cross_track/{e}",
)


@pytest.fixture(autouse=True)
def _rerun_home(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """Keep the rerun CLI's analytics files out of the home folder; make sure logging is on."""
    home = tmp_path_factory.mktemp("rerun-home")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(home / "config"))
    monkeypatch.setenv("XDG_DATA_HOME", str(home / "data"))
    monkeypatch.delenv("RERUN", raising=False)


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return paper_sim(0)


def diagonal_cells(sc: Scenario) -> np.ndarray:
    """A staircase path from the start to the goal (obstacles ignored: the data are synthetic)."""
    (r0, c0), (r1, c1) = sc.start, sc.goal
    n = max(r1 - r0, c1 - c0) + 1
    return np.column_stack([np.linspace(r0, r1, n).round(), np.linspace(c0, c1, n).round()]).astype(np.int64)


def fake_plans(sc: Scenario) -> list[PlanResult]:
    cells = tuple((int(r), int(c)) for r, c in diagonal_cells(sc))

    def metrics(energy: float) -> PathMetrics:
        return PathMetrics(cells=cells, length_m=25.0, steps=len(cells) - 1, mean_elevation=0.3,
                           solar_incidence=0.8, energy_j=energy, climb_m=1.0, max_slope_deg=10.0)

    return [PlanResult("astar", True, 100, 0.01, (metrics(300.0),)),
            PlanResult("pareto", True, 900, 0.2, (metrics(290.0), metrics(310.0), metrics(320.0)))]


def fake_trace(sc: Scenario, algorithm: str, k: int, steps: int, seed: int = 0) -> EpisodeTrace:
    """A synthetic episode driving along the staircase path."""
    rng = np.random.default_rng(seed)
    cells = diagonal_cells(sc)
    xy = cell_to_world(cells, sc.costmap.cell_size_m)
    u = np.linspace(0.0, len(xy) - 1, steps)
    x = np.interp(u, np.arange(len(xy)), xy[:, 0])
    y = np.interp(u, np.arange(len(xy)), xy[:, 1])
    z = np.interp(u, np.arange(len(xy)), sc.costmap.elevation_m[cells[:, 0], cells[:, 1]]) + 0.1
    yaw = np.full(steps, np.pi / 4)
    quat = np.column_stack([np.zeros(steps), np.zeros(steps), np.sin(yaw / 2), np.cos(yaw / 2)])
    power = 20.0 + rng.random(steps)
    dt = 0.02
    energy = np.cumsum(power * dt)
    series = {
        "time_s": np.arange(steps) * dt, "position_m": np.column_stack([x, y, z]), "quat_xyzw": quat,
        "wheel_power_w": power, "energy_j": energy, "electrical_energy_j": energy / 0.7,
        "planned_energy_j": energy * 0.95, "incidence": np.full(steps, 0.8),
        "planned_incidence": np.full(steps, 0.82), "speed_mps": np.full(steps, 0.5),
        "cross_track_m": 0.05 * rng.standard_normal(steps),
    }
    return EpisodeTrace(
        algorithm=algorithm, path_index=k, cells=cells, outcome="reached", reason="",
        distance_m=25.0, energy_j=float(energy[-1]), electrical_energy_j=float(energy[-1] / 0.7),
        solar_incidence=0.8, solar_incidence_distance=0.8, duration_s=float(series["time_s"][-1]),
        max_cross_track_m=0.1, rms_cross_track_m=0.05, rock_contacts=0, max_tilt_deg=8.0,
        series=series,
    )


def read_chunks(path: Path) -> dict[str, list[Any]]:
    """Chunks of the file's recording, by entity path (without the leading slash)."""
    from rerun.chunk import RrdReader

    out: dict[str, list[Any]] = defaultdict(list)
    for chunk in RrdReader(path).stream():
        out[chunk.entity_path.lstrip("/")].append(chunk)
    return out


def temporal_rows(chunks: list[Any]) -> int:
    return sum(c.num_rows for c in chunks if not c.is_static)


def column_values(chunks: list[Any], column: str) -> list[Any]:
    """All values of a component column over an entity's chunks (rows flattened)."""
    values: list[Any] = []
    for c in chunks:
        batch = c.to_record_batch()
        if column in batch.schema.names:
            for row in batch.column(column).to_pylist():
                values.extend(row or [])
    return values


def write_run(path: Path, sc: Scenario, traces: list[EpisodeTrace]) -> None:
    with RunRecording(path, scenario=sc, algorithms=ALGORITHMS) as rec:
        rec.log_plans(fake_plans(sc))
        for i, trace in enumerate(traces):
            rec.log_episode(i, trace)
        rec.log_summary("| path | planned J | simulated J |\n|---|---|---|\n| astar-0 | 300 | 310 |\n")


# -- the recording read back ----------------------------------------------------------------------


def test_recording_round_trip(tmp_path: Path, scenario: Scenario) -> None:
    traces = [fake_trace(scenario, "astar", 0, 600, seed=1), fake_trace(scenario, "pareto", 2, 450, seed=2)]
    path = recording_path(tmp_path / "logs", "paper-sim-0_seed0_test")
    write_run(path, scenario, traces)

    assert verify_rrd(path) is None
    chunks = read_chunks(path)
    entities = set(chunks)
    expected_static = {"world", "world/terrain", "world/obstacles", "world/sun", "world/plan/astar/0",
                       "world/plan/pareto/0", "world/plan/pareto/1", "world/plan/pareto/2", "summary"}
    assert expected_static <= entities
    for trace in traces:
        e = episode_name(trace)
        assert {f"world/rover/{e}", f"world/rover/{e}/body", f"world/rover/{e}/panel",
                f"world/trajectory/{e}"} <= entities
        assert temporal_rows(chunks[f"world/rover/{e}"]) == trace.steps
        for pattern in SERIES_ENTITIES:
            assert temporal_rows(chunks[pattern.format(e=e)]) == trace.steps, pattern
        for c in chunks[f"world/rover/{e}"]:
            if not c.is_static:
                assert c.timeline_names == ["sim_time"]
        energy = column_values(chunks[f"plots/mechanical_energy/{e}"], "Scalars:scalars")
        assert energy[-1] == pytest.approx(trace.energy_j, rel=1e-12)
        assert energy[-1] == pytest.approx(trace.summary()["energy_j"], rel=1e-12)
        electrical = column_values(chunks[f"plots/energy/{e}/electrical"], "Scalars:scalars")
        assert electrical[-1] == pytest.approx(trace.electrical_energy_j, rel=1e-12)

    h, w = scenario.costmap.shape
    vertices = column_values(chunks["world/terrain"], "Mesh3D:vertex_positions")
    triangles = column_values(chunks["world/terrain"], "Mesh3D:triangle_indices")
    assert len(vertices) == h * w
    assert len(triangles) == 2 * (h - 1) * (w - 1)
    boxes = column_values(chunks["world/obstacles"], "Boxes3D:centers")
    assert len(boxes) == int(scenario.costmap.obstacle.sum())

    scen = chunks["__properties/scenario"]
    assert column_values(scen, "name") == [scenario.name]
    assert column_values(scen, "seed") == [scenario.seed]
    assert column_values(scen, "algorithms") == ALGORITHMS
    software = chunks["__properties/software"]
    assert column_values(software, "package") == ["rover-pareto"]
    assert column_values(software, "rerun")[0].startswith("0.41")
    assert column_values(chunks["__properties/status"], "status") == ["complete"]

    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    (blueprint,) = reader.blueprints()
    parts: dict[str, list[Any]] = defaultdict(list)
    for chunk in reader.stream(store=blueprint):
        parts[chunk.entity_path].append(chunk)
    assert column_values(parts["/time_panel"], "TimePanelBlueprint:timeline") == ["sim_time"]
    views = [c for path_, cs in parts.items() if path_.startswith("/view/") for c in cs]
    kinds = column_values(views, "ViewBlueprint:class_identifier")
    origins = column_values(views, "ViewBlueprint:space_origin")
    assert "3D" in kinds and kinds.count("TimeSeries") == 5
    assert "/world" in origins and "/plots/energy" in origins


def test_terrain_mesh_follows_grid_convention(scenario: Scenario) -> None:
    cm = scenario.costmap
    vertices, triangles, colors = terrain_mesh(cm.elevation_m, cm.elevation_norm, cm.cell_size_m)
    h, w = cm.shape
    r, c = 5, 7
    v = vertices[r * w + c]
    assert v[:2] == pytest.approx(cell_to_world(np.array([r, c]), cm.cell_size_m))
    assert v[2] == pytest.approx(cm.elevation_m[r, c])
    tri = vertices[triangles].astype(float)
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (normals[:, 2] > 0).all()  # faces up: lit from above in the viewer
    assert colors.shape == (h * w, 3) and colors.dtype == np.uint8


# -- robust files ---------------------------------------------------------------------------------


def test_interrupted_run_still_verifies(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "interrupted.rrd"
    first = fake_trace(scenario, "astar", 0, 300)
    rec = RunRecording(path, scenario=scenario, algorithms=ALGORITHMS)
    with pytest.raises(KeyboardInterrupt):
        try:
            rec.log_plans(fake_plans(scenario))
            rec.log_episode(0, first)
            raise KeyboardInterrupt
        finally:
            rec.close()
    rec.close()  # idempotent
    assert verify_rrd(path) is None
    chunks = read_chunks(path)
    assert temporal_rows(chunks["plots/mechanical_energy/astar-0"]) == first.steps


def test_failed_run_in_context_manager_verifies_and_records_status(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "failed.rrd"
    with pytest.raises(RuntimeError), RunRecording(path, scenario=scenario, algorithms=ALGORITHMS) as rec:
        rec.log_plans(fake_plans(scenario))
        rec.log_episode(0, fake_trace(scenario, "astar", 0, 200))
        raise RuntimeError("MuJoCo diverged")
    assert verify_rrd(path) is None
    status = column_values(read_chunks(path)["__properties/status"], "status")
    assert status == ["failed: RuntimeError: MuJoCo diverged"]

    path2 = tmp_path / "ctrl-c.rrd"
    with pytest.raises(KeyboardInterrupt), RunRecording(path2, scenario=scenario, algorithms=ALGORITHMS):
        raise KeyboardInterrupt
    assert verify_rrd(path2) is None
    assert column_values(read_chunks(path2)["__properties/status"], "status") == ["interrupted"]


def test_failed_episode_series_and_bad_series(tmp_path: Path, scenario: Scenario,
                                              caplog: pytest.LogCaptureFixture) -> None:
    """A short failed episode, an empty one and a series of the wrong length never crash a run."""
    tipped = dataclasses.replace(fake_trace(scenario, "astar", 0, 40), outcome="tipped", reason="roll 95 deg")
    bad = fake_trace(scenario, "pareto", 0, 50)
    bad.series["speed_mps"] = np.zeros(49)
    empty = fake_trace(scenario, "pareto", 1, 10)
    empty.series.clear()
    path = tmp_path / "odd.rrd"
    with caplog.at_level(logging.WARNING, logger="sim.recording.session"):
        write_run(path, scenario, [tipped, bad, empty, fake_trace(scenario, "astar", 0, 30)])
    assert verify_rrd(path) is None
    assert "speed_mps" in caplog.text
    chunks = read_chunks(path)
    assert temporal_rows(chunks["plots/speed/astar-0"]) == 40
    assert "plots/speed/pareto-0" not in chunks or temporal_rows(chunks["plots/speed/pareto-0"]) == 0
    assert temporal_rows(chunks["plots/mechanical_energy/pareto-0"]) == 50
    assert temporal_rows(chunks["plots/power/astar-0.3"]) == 30  # repeated name gets the index
    events = [t for name, cs in chunks.items() if name.startswith("events/") for t in column_values(cs, "TextLog:text")]
    assert any("tipped" in e for e in events)


def test_verify_rejects_truncated_and_foreign_files(tmp_path: Path, scenario: Scenario) -> None:
    good = tmp_path / "good.rrd"
    write_run(good, scenario, [fake_trace(scenario, "astar", 0, 2000)])
    data = good.read_bytes()
    truncated = tmp_path / "truncated.rrd"
    truncated.write_bytes(data[: len(data) // 2])
    assert verify_rrd(truncated) is not None
    garbage = tmp_path / "garbage.rrd"
    garbage.write_text("not a recording\n")
    assert verify_rrd(garbage) is not None  # the CLI itself exits 0 here ("0 files verified")
    assert verify_rrd(tmp_path / "missing.rrd") is not None


# -- disabled and refused recordings ---------------------------------------------------------------


def test_disabled_recording_is_a_no_op(tmp_path: Path) -> None:
    # In a fresh interpreter: a disabled recording takes plans, episodes and a summary, never
    # imports rerun and writes nothing into the working folder it runs in.
    import subprocess
    import sys

    code = """
import sys
from planner.scenarios import paper_sim
from planner.plan import plan_all, prepare
from sim.recording.session import RunRecording
sc = paper_sim(3)
results = plan_all(prepare(sc), ["astar"])
with RunRecording(None, scenario=sc, algorithms=["astar"]) as rec:
    assert rec.path is None and not rec.enabled
    rec.log_plans(results)
    rec.log_summary("x")
rec.close()
print("rerun" in sys.modules, any(m.startswith("rerun") for m in sys.modules))
"""
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False", "False"]
    assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.parametrize("value", ["off", "OFF", "0", "false"])
def test_rerun_off_is_refused(tmp_path: Path, scenario: Scenario, monkeypatch: pytest.MonkeyPatch,
                              value: str) -> None:
    monkeypatch.setenv("RERUN", value)
    with pytest.raises(InputError, match="RERUN"):
        check_rerun_enabled()
    with pytest.raises(InputError, match="--no-log"):
        RunRecording(tmp_path / "x.rrd", scenario=scenario, algorithms=ALGORITHMS)
    assert not (tmp_path / "x.rrd").exists()
    RunRecording(None, scenario=scenario, algorithms=ALGORITHMS).close()  # --no-log still works


def test_unwritable_log_folder_is_one_line_input_error(tmp_path: Path, scenario: Scenario) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    with pytest.raises(InputError) as info:
        recording_path(blocker / "logs", "stem")
    assert "\n" not in str(info.value) and "logs" in str(info.value)
    with pytest.raises(InputError):
        RunRecording(blocker / "logs" / "x.rrd", scenario=scenario, algorithms=ALGORITHMS)


# -- rover view -----------------------------------------------------------------------------------


def test_view_missing_and_invalid_files_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["view", str(tmp_path / "nope.rrd")]) == 2
    bad = tmp_path / "bad.rrd"
    bad.write_text("hello")
    assert cli_main(["view", str(bad)]) == 2
    empty = tmp_path / "empty.rrd"
    empty.write_bytes(b"")
    assert cli_main(["view", str(empty)]) == 2
    assert cli_main(["view", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("rover view: error:") for line in err)


def test_view_headless_says_why(tmp_path: Path, scenario: Scenario, monkeypatch: pytest.MonkeyPatch,
                                capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "run.rrd"
    write_run(path, scenario, [fake_trace(scenario, "astar", 0, 20)])
    for name in cmd_view.DISPLAY_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(cmd_view.sys, "platform", "linux")
    launched: list[list[str]] = []
    monkeypatch.setattr(cmd_view.subprocess, "run", lambda cmd, **kw: launched.append(cmd))
    assert cli_main(["view", str(path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "headless" in err[0] and "--web" in err[0]
    assert launched == []


def test_view_launches_the_viewer(tmp_path: Path, scenario: Scenario, monkeypatch: pytest.MonkeyPatch,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "run.rrd"
    write_run(path, scenario, [fake_trace(scenario, "astar", 0, 20)])
    monkeypatch.setenv("DISPLAY", ":0")
    launched: list[list[str]] = []
    monkeypatch.setattr(cmd_view, "run_viewer", lambda cmd, **kw: launched.append(cmd) or 0)
    assert cli_main(["view", str(path)]) == 0
    cmd = launched[-1]
    assert cmd[-1] == str(path)
    assert Path(cmd[0]).name == "rerun" or cmd[1:3] == ["-m", "rerun_cli"]
    assert cli_main(["view", "--web", "--port", "9111", "--grpc-port", "9222", str(path)]) == 0
    assert "--web-viewer" in launched[-1] and "9111" in launched[-1] and "127.0.0.1" in launched[-1]
    assert launched[-1][launched[-1].index("--port") + 1] == "9222"
    # the printed address opens the recording (the viewer page with ?url= naming the gRPC server)
    err = capsys.readouterr().err
    assert "http://127.0.0.1:9111/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9222%2Fproxy" in err


def test_web_viewer_url() -> None:
    from sim.recording.rrdfile import web_viewer_url

    assert web_viewer_url() == "http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy"
    assert web_viewer_url("0.0.0.0", 8000, 8001).startswith("http://127.0.0.1:8000/?url=")
    assert "%5B%3A%3A1%5D" in web_viewer_url("::1")


def test_view_rejects_files_that_only_look_like_recordings(tmp_path: Path, scenario: Scenario) -> None:
    from sim.recording.rrdfile import rrd_header_problem

    good = tmp_path / "good.rrd"
    write_run(good, scenario, [fake_trace(scenario, "astar", 0, 50)])
    data = good.read_bytes()
    assert rrd_header_problem(good) is None
    cases = {"magic-garbage": b"RRF" + b"garbage" * 20, "header-garbage": data[:12] + b"garbage" * 20,
             "header-only": data[:12], "bad-version": b"RRF2\x07\x00\x00\x00" + data[8:200],
             "first-cut": data[:20]}
    for name, content in cases.items():
        path = tmp_path / f"{name}.rrd"
        path.write_bytes(content)
        assert rrd_header_problem(path) is not None, name
        with pytest.raises(InputError, match="not a rerun recording"):
            cmd_view.check_recording_file(path)
    # a recording still being written (cut inside a later message, no footer) opens
    growing = tmp_path / "growing.rrd"
    growing.write_bytes(data[: len(data) // 2])
    assert cmd_view.check_recording_file(growing) == growing


def test_view_stops_the_viewer_and_what_it_started(tmp_path: Path) -> None:
    """SIGTERM to ``rover view`` stops the viewer's whole process group (here: a shell and a child)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    pids = tmp_path / "pids"
    script = f"""
import sys
from sim.cli.view import run_viewer
sys.exit(run_viewer(["sh", "-c", "sleep 300 & echo $$ $! > {pids}; wait"]))
"""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parents[1]))
    proc = subprocess.Popen([sys.executable, "-c", script], env=env)
    deadline = time.monotonic() + 30
    while not (pids.exists() and len(pids.read_text().split()) == 2) and time.monotonic() < deadline:
        time.sleep(0.05)
    shell, child = (int(v) for v in pids.read_text().split())
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 128 + signal.SIGTERM
    time.sleep(0.2)
    assert not [pid for pid in (shell, child) if _alive(pid)]


def _alive(pid: int) -> bool:
    """Whether a process runs (a zombie nobody reaped, as under a container's init, does not)."""
    import os

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return True
    return state not in ("Z", "X")


def test_headless_reason() -> None:
    assert cmd_view.headless_reason({}, "linux") is not None
    assert cmd_view.headless_reason({"DISPLAY": ":1"}, "linux") is None
    assert cmd_view.headless_reason({"WAYLAND_DISPLAY": "wayland-0"}, "linux") is None
    assert cmd_view.headless_reason({}, "darwin") is None


# -- what the viewer shows -------------------------------------------------------------------------


def test_shared_paths_energies_and_events(tmp_path: Path, scenario: Scenario) -> None:
    """Episodes on the same path say so; energies are named; each episode's event is at its end time."""
    from sim.recording.world import offset_sideways, shared_path_groups

    first, second = fake_trace(scenario, "astar", 0, 300), fake_trace(scenario, "pareto", 0, 200)
    path = tmp_path / "shared.rrd"
    write_run(path, scenario, [first, second])  # fake plans: every path is the same staircase
    chunks = read_chunks(path)
    summary = column_values(chunks["summary"], "TextDocument:text")[0]
    assert "energy J planned / electrical" in summary and "mechanical J" in summary
    assert "pareto-0 (= astar-0)" in summary and "same path as" in summary
    assert "astar blue" in summary and "pareto orange" in summary
    assert "simulated J" in column_values(chunks["tables/run"], "TextDocument:text")[0]  # the caller's table
    labels = column_values(chunks["world/plan_labels"], "Points3D:labels")
    assert labels == ["astar-0 = pareto-0 = pareto-1 = pareto-2 (same path)"]
    names = column_values(chunks["plots/energy/pareto-0/electrical"], "SeriesLines:names")
    assert names == ["pareto-0 (= astar-0)"]
    assert column_values(chunks["plots/energy/pareto-0/planned"], "SeriesLines:names") == ["planned (light)"]
    events = {name: column_values(cs, "TextLog:text")[0] for name, cs in chunks.items() if name.startswith("events/")}
    assert set(events) == {"events/astar-0", "events/pareto-0"}
    assert "planned 300 J" in events["events/astar-0"] and "mechanical" in events["events/astar-0"]
    assert "same path as astar-0" in events["events/pareto-0"]
    (event_chunk,) = [c for c in chunks["events/pareto-0"] if not c.is_static]
    assert event_chunk.timeline_names == ["sim_time"]

    groups = shared_path_groups([("a", np.array([[0, 0], [1, 1]])), ("b", np.array([[0, 0], [1, 1]])),
                                 ("c", np.array([[0, 0], [1, 0]]))])
    assert groups == [["a", "b"]]
    line = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    assert offset_sideways(line, 0.5)[:, 1] == pytest.approx([0.5, 0.5, 0.5])  # left of +x is +y


def test_blueprint_spans_the_episodes_and_keeps_legends_small(tmp_path: Path, scenario: Scenario) -> None:
    from rerun.chunk import RrdReader

    path = tmp_path / "bp.rrd"
    write_run(path, scenario, [fake_trace(scenario, "astar", 0, 20)])
    reader = RrdReader(path)
    (blueprint,) = reader.blueprints()
    parts: dict[str, list[Any]] = defaultdict(list)
    for chunk in reader.stream(store=blueprint):
        parts[chunk.entity_path].append(chunk)
    axes = [c for p, cs in parts.items() if p.endswith("/TimeAxis") for c in cs]
    legends = [c for p, cs in parts.items() if p.endswith("/PlotLegend") for c in cs]
    assert len({c.entity_path for c in axes}) == 5 and len({c.entity_path for c in legends}) == 5
    visible = column_values(legends, "PlotLegend:visible")
    assert sorted(bool(v) for v in visible) == [False, False, False, True, True]
    assert all(v == 1 for v in column_values(legends, "PlotLegend:corner"))  # LeftTop


def test_live_arguments() -> None:
    import argparse

    from sim.recording.session import DEFAULT_CONNECT_URL, add_live_arguments, live_from_args

    parser = argparse.ArgumentParser()
    add_live_arguments(parser)
    assert live_from_args(parser.parse_args([])) is None
    assert live_from_args(parser.parse_args(["--connect"])).connect == DEFAULT_CONNECT_URL
    assert live_from_args(parser.parse_args(["--connect", "9877"])).connect == "rerun+http://127.0.0.1:9877/proxy"
    assert live_from_args(parser.parse_args(["--connect", "host:1"])).connect == "rerun+http://host:1/proxy"
    live = live_from_args(parser.parse_args(["--serve-web", "--web-port", "9300", "--grpc-port", "9301"]))
    assert live.serve_web and live.url == "http://127.0.0.1:9300/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9301%2Fproxy"
    with pytest.raises(InputError):
        live_from_args(parser.parse_args(["--connect", "http://x/y"]))


def _free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def test_connect_streams_to_a_viewer_and_still_writes_the_file(tmp_path: Path, scenario: Scenario) -> None:
    """``--connect``: a rerun server (standing in for a viewer) receives the run; the .rrd is complete."""
    import subprocess
    import time

    from sim.recording.rrdfile import rerun_cli_command
    from sim.recording.session import LiveViewing

    port = _free_port()
    received = tmp_path / "received.rrd"
    server = subprocess.Popen([*rerun_cli_command(), "--serve-grpc", "--port", str(port), "--save", str(received)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.5)
        path = tmp_path / "live.rrd"
        live = LiveViewing(connect=f"rerun+http://127.0.0.1:{port}/proxy")
        with RunRecording(path, scenario=scenario, algorithms=ALGORITHMS, live=live) as rec:
            assert rec.viewer_url is None
            rec.log_plans(fake_plans(scenario))
            rec.log_episode(0, fake_trace(scenario, "astar", 0, 100))
            rec.log_summary("| a |\n|---|\n| 1 |\n")
        assert verify_rrd(path) is None
        assert temporal_rows(read_chunks(path)["world/rover/astar-0"]) == 100
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not (received.exists() and received.stat().st_size > 10_000):
            time.sleep(0.2)
        assert received.exists() and received.stat().st_size > 10_000
    finally:
        server.terminate()
        server.wait(timeout=20)


def test_serve_web_writes_the_file_and_gives_the_address(tmp_path: Path, scenario: Scenario) -> None:
    from sim.recording.session import LiveViewing

    live = LiveViewing(serve_web=True, web_port=_free_port(), grpc_port=_free_port())
    path = tmp_path / "served.rrd"
    with RunRecording(path, scenario=scenario, algorithms=ALGORITHMS, live=live) as rec:
        assert rec.viewer_url == live.url and f":{live.web_port}/?url=" in live.url
        rec.log_plans(fake_plans(scenario))
        rec.log_episode(0, fake_trace(scenario, "astar", 0, 50))
    assert verify_rrd(path) is None
