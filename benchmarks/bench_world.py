"""Cost of the ground-truth world: a ``mars`` episode's physics on the map world, on the rough world
(fine heightfield, hidden rocks near the path), and with the rover sensing (scans at 1 Hz, belief
updates, no replanning so that all three drive the same plan for the same simulated time).

    python -m benchmarks.bench_world [--algorithm astar-po] [--seed 0] [--repeat 2]

Prints wall time per simulated second for each, the real-time factor (simulated / wall, one core)
and the ratios rough / map (goal: a real-time factor of at least 10 on the rough world) and
sensing / rough (goal: sensing adds at most 20 %). The rough world's drive is cut short when the
rover meets a hidden hazard; the ratios are per simulated second, so they compare like with like.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from planner.plan import plan
from planner.scenarios import load_scenario
from sim.physics.episode import EpisodeConfig, run_episode
from sim.physics.navigator import NavigationConfig
from sim.world.truth import WorldParams, build_ground_truth


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algorithm", default="astar-po")
    ap.add_argument("--seed", type=int, default=0, help="world seed")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    sc = load_scenario("mars")
    cells = np.array(plan(sc, args.algorithm).paths[0].cells)
    truth = build_ground_truth(sc, WorldParams.mars(), args.seed)
    cases = {"map": {}, "rough": {"truth": truth},
             "rough + sensing": {"truth": truth, "navigation": NavigationConfig(args.algorithm, replan=False)}}
    run_episode(sc, cells[:3], "warm", 0, EpisodeConfig(), truth=truth,
                navigation=NavigationConfig(args.algorithm, replan=False))  # compile the numba kernels
    per_s = {}
    for name, kw in cases.items():
        best = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            trace = run_episode(sc, cells, args.algorithm, 0, EpisodeConfig(), **kw)
            wall = time.perf_counter() - t0
            best = min(best, wall / max(trace.duration_s, 1e-9))
        per_s[name] = best
        print(f"{name:16s} {trace.outcome:8s} {trace.duration_s:6.0f} s simulated  {1e3 * best:6.1f} ms wall per "
              f"simulated s  real-time factor {1 / best:5.1f}")
    print(f"rough / map {per_s['rough'] / per_s['map']:.2f}   real-time factor on the rough world "
          f"{1 / per_s['rough']:.1f} (goal >= 10)")
    print(f"sensing / rough {per_s['rough + sensing'] / per_s['rough']:.2f} (goal <= 1.20)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
