"""Step cost of the rocks: every rock of ``mars`` as a box geom against only those near the path.

Both scenes hold the same heightfield and rover at the start of the ``astar-po`` path; the rover
drives straight ahead at a constant wheel command for the same number of steps in each. Prints
microseconds per ``mj_step`` and the ratio all / near. Run: ``python -m benchmarks.bench_rocks``.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from planner.plan import plan
from planner.scenarios import load_scenario
from sim.physics.scene import build_scene


def step_time_us(model: mujoco.MjModel, steps: int) -> float:
    """Mean wall time of one ``mj_step`` with every actuator at a quarter of its range."""
    data = mujoco.MjData(model)
    data.ctrl[:] = 0.25 * model.actuator_ctrlrange[:, 1]
    mujoco.mj_step(model, data, 10)
    t0 = time.perf_counter()
    mujoco.mj_step(model, data, steps)
    return (time.perf_counter() - t0) / steps * 1e6


def main() -> None:
    """Run the benchmark."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sc = load_scenario("mars")
    cells = np.array(plan(sc, "astar-po").paths[0].cells)
    near = build_scene(sc, cells, rock_margin_cells=3)
    every = build_scene(sc, cells, rock_margin_cells=None)
    t_near = min(step_time_us(near.model, args.steps) for _ in range(args.repeat))
    t_all = min(step_time_us(every.model, args.steps) for _ in range(args.repeat))
    print(f"mars, {len(near.rock_cells)} rocks within 3 cells of the path: {t_near:7.1f} us/step")
    print(f"mars, all {len(every.rock_cells)} rocks:                        {t_all:7.1f} us/step")
    print(f"ratio all / near = {t_all / t_near:.2f}")


if __name__ == "__main__":
    main()
