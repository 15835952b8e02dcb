"""Logging overhead of the rerun recording against the simulation it records.

Times a realistic run's recording -- the ``mars`` scenario's static world and plans, then
``--episodes`` episodes of ``--steps`` control steps each (one transform and eight scalar series per
step) -- and compares it with the time MuJoCo takes to simulate the same number of control steps: a
four-wheel rover with velocity-controlled wheels driving back and forth on the scenario's
heightfield, stepped at ``--dt`` with ``--substeps`` physics steps per control step, its pose and
wheel power copied into NumPy buffers each control step (a lower bound on what the episode runner does, so the ratio
printed is an upper bound). Goal: the recording adds at most 5 %.

With ``--real`` it times the real thing instead: the scenario is planned with ``--algorithm``
(default ``astar-norm`` and ``astar-po``), up to ``--episodes`` paths are driven by the episode
runner (``sim.physics.episode.run_episode``) and the recording calls are timed against the episodes.

Run: ``python benchmarks/bench_logging.py [--episodes 4] [--steps 20000] [--real]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from planner.grid import cell_to_world
from planner.objectives import PathMetrics
from planner.plan import PlanResult
from planner.scenarios import Scenario, load_scenario
from sim.physics.trace import EpisodeTrace
from sim.recording.rrdfile import verify_rrd
from sim.recording.session import RunRecording

GOAL = 0.05

ROVER_XML = """
<mujoco model="bench">
  <option timestep="{dt}" integrator="implicitfast" cone="elliptic" impratio="10" solver="Newton"/>
  <asset>
    <hfield name="terrain" nrow="{nrow}" ncol="{ncol}" size="{sx} {sy} {sz} 1"/>
  </asset>
  <default>
    <default class="wheel">
      <joint type="hinge" axis="0 1 0" damping="0.001"/>
      <geom type="cylinder" size="0.1 0.04" zaxis="0 1 0" mass="1" condim="6" priority="1"
            friction="0.8 0.02 0.01"/>
    </default>
  </default>
  <worldbody>
    <geom type="hfield" hfield="terrain" pos="{px} {py} 0"/>
    <body name="rover" pos="{x0} {y0} {z0}">
      <freejoint/>
      <geom type="box" size="0.22 0.15 0.05" pos="0 0 0.05" mass="14"/>
      <body pos="0.2 0.22 0" childclass="wheel"><joint name="fl"/><geom/></body>
      <body pos="0.2 -0.22 0" childclass="wheel"><joint name="fr"/><geom/></body>
      <body pos="-0.2 0.22 0" childclass="wheel"><joint name="rl"/><geom/></body>
      <body pos="-0.2 -0.22 0" childclass="wheel"><joint name="rr"/><geom/></body>
    </body>
  </worldbody>
  <actuator>
    <velocity joint="fl" kv="6" ctrlrange="-8 8" forcerange="-6 6"/>
    <velocity joint="fr" kv="6" ctrlrange="-8 8" forcerange="-6 6"/>
    <velocity joint="rl" kv="6" ctrlrange="-8 8" forcerange="-6 6"/>
    <velocity joint="rr" kv="6" ctrlrange="-8 8" forcerange="-6 6"/>
  </actuator>
</mujoco>
"""


def simulate(sc: Scenario, steps: int, dt: float, substeps: int) -> tuple[float, float, int]:
    """Seconds MuJoCo takes for ``steps`` control steps of a rover on the scenario's terrain.

    Returns
    -------
    seconds, distance_m, contacts
        The wall time, the horizontal distance the rover drove and its contacts at the end (a
        sanity check that it drove on the terrain rather than falling through it).
    """
    import mujoco

    cm = sc.costmap
    rows, cols = cm.shape
    s = cm.cell_size_m
    relief = max(cm.relief_m, 1e-3)
    # Vertices on cell centres: n vertices span 2 * size = (n - 1) * s, vertex c at x = (c + 0.5) s.
    sx, sy = 0.5 * (cols - 1) * s, 0.5 * (rows - 1) * s
    # Drive back and forth (2 m) along the diagonal of the level start pad, facing the goal corner: the
    # rover stays on the terrain, its four wheels in contact, for any number of steps.
    pad = (min(sc.start[0] + 2, rows - 1), min(sc.start[1] + 2, cols - 1))
    x0, y0 = cell_to_world(np.array(pad), s)
    xml = ROVER_XML.format(dt=dt, nrow=rows, ncol=cols, sx=sx, sy=sy, sz=relief, px=sx + 0.5 * s,
                           py=sy + 0.5 * s, x0=x0, y0=y0, z0=float(cm.elevation_m[pad]) + 0.15)
    model = mujoco.MjModel.from_xml_string(xml)
    model.hfield_data[:] = cm.elevation_norm.reshape(-1)
    data = mujoco.MjData(model)
    data.qpos[3:7] = [np.cos(np.pi / 8), 0.0, 0.0, np.sin(np.pi / 8)]  # heading 45 deg
    position = np.empty((steps, 3))
    quat = np.empty((steps, 4))
    power = np.empty(steps)
    wheels = np.arange(model.nv - 4, model.nv)
    heading = np.pi / 4
    forward = 1.0
    t0 = time.perf_counter()
    for i in range(steps):
        # A heading and lateral-error controller keeps the rover on the diagonal through the pad.
        dx, dy = data.qpos[0] - x0, data.qpos[1] - y0
        along, lateral = (dx + dy) / np.sqrt(2), (dy - dx) / np.sqrt(2)
        if along > 1.0:
            forward = -1.0
        elif along < -1.0:
            forward = 1.0
        w, qx, qy, qz = data.qpos[3:7]
        yaw = np.arctan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
        turn = 2.0 * np.arctan2(np.sin(heading - yaw), np.cos(heading - yaw)) - forward * lateral
        left, right = (forward * 0.4 - 0.22 * turn) / 0.1, (forward * 0.4 + 0.22 * turn) / 0.1
        data.ctrl[:] = (left, right, left, right)
        mujoco.mj_step(model, data, nstep=substeps)
        position[i] = data.qpos[:3]
        quat[i] = data.qpos[[4, 5, 6, 3]]
        power[i] = np.maximum(data.actuator_force * data.qvel[wheels], 0.0).sum()
    seconds = time.perf_counter() - t0
    distance = float(np.linalg.norm(np.diff(position[:, :2], axis=0), axis=1).sum())
    return seconds, distance, int(data.ncon)


def fake_run(sc: Scenario, episodes: int, steps: int, dt: float) -> tuple[list[PlanResult], list[EpisodeTrace]]:
    """Plans and traces of the sizes a real run produces (the values are synthetic)."""
    rng = np.random.default_rng(0)
    rows, cols = sc.costmap.shape
    n = max(rows, cols)
    cells = np.column_stack([np.linspace(0, rows - 1, n).round(), np.linspace(0, cols - 1, n).round()])
    cells = cells.astype(np.int64)
    metrics = PathMetrics(cells=tuple(map(tuple, cells.tolist())), length_m=140.0, steps=n - 1,
                          mean_elevation=0.5, solar_incidence=0.8, energy_j=5000.0, climb_m=30.0,
                          max_slope_deg=20.0)
    algorithms = ["astar", "astar-po", "pareto"]
    plans = [PlanResult(a, True, 1000, 0.1, (metrics,) * (20 if a == "pareto" else 1)) for a in algorithms]
    xy = cell_to_world(cells, sc.costmap.cell_size_m)
    traces = []
    for e in range(episodes):
        u = np.linspace(0, n - 1, steps)
        pos = np.column_stack([np.interp(u, np.arange(n), xy[:, 0]), np.interp(u, np.arange(n), xy[:, 1]),
                               rng.random(steps)])
        q = rng.standard_normal((steps, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        power = 20 + rng.random(steps)
        energy = np.cumsum(power) * dt
        series = {"time_s": np.arange(steps) * dt, "position_m": pos, "quat_xyzw": q,
                  "wheel_power_w": power, "energy_j": energy, "electrical_energy_j": energy / 0.7,
                  "planned_energy_j": energy * 0.95, "incidence": rng.random(steps),
                  "planned_incidence": rng.random(steps), "speed_mps": rng.random(steps),
                  "cross_track_m": rng.standard_normal(steps)}
        alg = algorithms[e % len(algorithms)]
        traces.append(EpisodeTrace(alg, e, cells, "reached", "", 140.0, float(energy[-1]),
                                   float(energy[-1] / 0.7), 0.8, 0.8, float(series["time_s"][-1]),
                                   0.3, 0.1, 0, 15.0, series))
    return plans, traces


def record(path: Path, sc: Scenario, plans: list[PlanResult], traces: list[EpisodeTrace]) -> dict[str, float]:
    """Write the recording; seconds spent in each part."""
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    rec = RunRecording(path, scenario=sc, algorithms=[p.algorithm for p in plans])
    t1 = time.perf_counter()
    try:
        rec.log_plans(plans)
        t2 = time.perf_counter()
        for i, trace in enumerate(traces):
            rec.log_episode(i, trace)
        t3 = time.perf_counter()
        rec.log_summary("| path | energy |\n|---|---|\n" + "".join(f"| {i} | 1 |\n" for i in range(len(traces))))
    finally:
        rec.close()
    t4 = time.perf_counter()
    times.update(open=t1 - t0, plans=t2 - t1, episodes=t3 - t2, close=t4 - t3, total=t4 - t0)
    return times


def real_run(sc: Scenario, algorithms: list[str], episodes: int, path: Path) -> None:
    """Plan, drive up to ``episodes`` paths with the episode runner and record them; print the times."""
    from planner.plan import plan_all, prepare
    from sim.experiments.compare import Comparison, summary_markdown
    from sim.physics.episode import EpisodeConfig, run_episode

    results = plan_all(prepare(sc), algorithms)
    sim_s = 0.0
    comparisons = []
    t0 = time.perf_counter()
    rec = RunRecording(path, scenario=sc, algorithms=algorithms)
    rec.log_plans(results)
    log_s = time.perf_counter() - t0
    steps = 0
    try:
        jobs = [(r.algorithm, k, p) for r in results for k, p in enumerate(r.paths)][:episodes]
        for i, (algorithm, k, p) in enumerate(jobs):
            t0 = time.perf_counter()
            trace = run_episode(sc, np.array(p.cells), algorithm, k, EpisodeConfig(rock_margin_cells=3))
            t1 = time.perf_counter()
            rec.log_episode(i, trace)
            t2 = time.perf_counter()
            sim_s += t1 - t0
            log_s += t2 - t1
            steps += trace.steps
            comparisons.append(Comparison(algorithm, k, p, trace))
        t0 = time.perf_counter()
        rec.log_summary(summary_markdown(sc, comparisons))
    finally:
        rec.close()
    log_s += time.perf_counter() - t0
    ratio = log_s / sim_s
    print(f"scenario {sc.name}: {len(comparisons)} real episodes, {steps} recorded steps")
    print(f"episodes (sim.physics.episode.run_episode): {sim_s:.2f} s; recording: {log_s * 1000:.0f} ms; file "
          f"{path.stat().st_size / 1e6:.1f} MB, verify: {verify_rrd(path) or 'ok'}")
    print(f"overhead: {100 * ratio:.2f} % of the simulation time (goal <= {100 * GOAL:.0f} %): "
          f"{'PASS' if ratio <= GOAL else 'FAIL'}")


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the overhead ratio."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="mars")
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--steps", type=int, default=20_000, help="control steps per episode")
    parser.add_argument("--dt", type=float, default=0.005, help="physics timestep, s")
    parser.add_argument("--substeps", type=int, default=4, help="physics steps per control step")
    parser.add_argument("--sim-steps", type=int, default=None,
                        help="control steps actually simulated for the baseline (scaled up; default: all)")
    parser.add_argument("--real", action="store_true", help="time real episodes (see the module docstring)")
    parser.add_argument("--algorithm", "-a", action="append", default=None, help="with --real; repeatable")
    args = parser.parse_args(argv)
    sc = load_scenario(args.scenario)
    if args.real:
        with tempfile.TemporaryDirectory() as tmp:
            os.environ.setdefault("XDG_CONFIG_HOME", str(Path(tmp) / "config"))
            os.environ.setdefault("XDG_DATA_HOME", str(Path(tmp) / "data"))
            real_run(sc, args.algorithm or ["astar-norm", "astar-po"], args.episodes, Path(tmp) / "real.rrd")
        return 0
    control_dt = args.dt * args.substeps
    total = args.episodes * args.steps
    plans, traces = fake_run(sc, args.episodes, args.steps, control_dt)

    with tempfile.TemporaryDirectory() as tmp:
        os.environ.setdefault("XDG_CONFIG_HOME", str(Path(tmp) / "config"))
        os.environ.setdefault("XDG_DATA_HOME", str(Path(tmp) / "data"))
        path = Path(tmp) / "bench.rrd"
        record(Path(tmp) / "warmup.rrd", sc, plans[:1], traces[:1])  # imports, first-call costs
        times = record(path, sc, plans, traces)
        size_mb = path.stat().st_size / 1e6
        problem = verify_rrd(path)

    sim_steps = min(args.sim_steps or total, total)
    sim_s, distance, contacts = simulate(sc, sim_steps, args.dt, args.substeps)
    sim_s *= total / sim_steps
    ratio = times["total"] / sim_s
    print(f"scenario {sc.name}: {args.episodes} episodes x {args.steps} control steps "
          f"({args.substeps} x {args.dt} s physics steps each)")
    print(f"simulation (MuJoCo, simple rover on the {sc.costmap.shape[0]}x{sc.costmap.shape[1]} "
          f"heightfield): {sim_s:.2f} s, {1e6 * sim_s / total:.0f} us per control step"
          + (f" (scaled from {sim_steps} steps)" if sim_steps < total else "")
          + f"; drove {distance:.0f} m, {contacts} contacts at the end")
    print("recording: " + ", ".join(f"{k} {v * 1000:.0f} ms" for k, v in times.items())
          + f"; file {size_mb:.1f} MB, verify: {'ok' if problem is None else problem}")
    print(f"overhead: {100 * ratio:.2f} % of the simulation time (goal <= {100 * GOAL:.0f} %): "
          f"{'PASS' if ratio <= GOAL else 'FAIL'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
