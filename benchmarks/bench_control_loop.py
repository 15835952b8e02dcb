"""Control-loop overhead: a full episode's physics steps per second over ``mj_step`` alone.

The episode (:func:`sim.physics.episode.simulate`: sensor recording, controller, failure checks and the
meters computed afterwards) runs on the ``mars`` scene along the ``astar-po`` path. The baseline
then replays the episode's recorded wheel commands on a fresh ``MjData`` of the same model, calling
only ``mj_step`` (MuJoCo is deterministic, so it steps through the same states and contacts).

    ratio = (steps / episode wall time) / (steps / baseline wall time)     goal: >= 0.85
    real-time factor = simulated seconds / episode wall time

Usage: ``python benchmarks/bench_control_loop.py [--scenario mars] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from planner.plan import plan
from planner.scenarios import load_scenario
from sim.physics.episode import EpisodeConfig, simulate
from sim.physics.scene import build_scene


def main() -> int:
    """Run the benchmark and print the ratio and the real-time factor."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="mars")
    ap.add_argument("--algorithm", default="astar-po")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    cells = np.array(plan(sc, args.algorithm).paths[0].cells)
    config = EpisodeConfig()
    scene = build_scene(sc, cells, rock_margin_cells=config.rock_margin_cells)
    m = scene.model
    nstep = config.control_period_steps
    settle = max(1, int(round(config.settle_s / m.opt.timestep)))
    best_ep = best_base = float("inf")
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        trace = simulate(scene, sc, args.algorithm, 0, config)
        best_ep = min(best_ep, time.perf_counter() - t0)
        cmd = trace.series["wheel_cmd_radps"]
        d = mujoco.MjData(m)
        t0 = time.perf_counter()
        mujoco.mj_forward(m, d)
        mujoco.mj_step(m, d, settle)
        ctrl = d.ctrl
        for wl, wr in cmd[:-1]:  # the last row ends the episode without a step
            scene.drive(ctrl, wl, wr)
            mujoco.mj_step(m, d, nstep)
        best_base = min(best_base, time.perf_counter() - t0)
    steps = settle + (trace.steps - 1) * nstep
    ratio = best_base / best_ep
    print(f"{args.scenario} {args.algorithm}: outcome {trace.outcome}, {trace.steps} control periods, "
          f"{steps} physics steps (dt {m.opt.timestep} s, control every {nstep} steps)")
    print(f"episode   {best_ep:7.2f} s  {steps / best_ep:8.0f} steps/s  "
          f"real-time factor {trace.duration_s / best_ep:5.1f}")
    print(f"mj_step   {best_base:7.2f} s  {steps / best_base:8.0f} steps/s  "
          f"({1e6 * best_base / steps:.0f} us/step)")
    print(f"ratio {ratio:.3f} (goal >= 0.85)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
