"""``astar-po`` against ``astar-norm`` on ``mars`` (the paper reports A*-PO 1.17x slower).

Search time only (tables built once, JIT warmed), best of N, at sun azimuth 70 and 250 deg, and
the same for the previous kernel (linear scans of the open list, ``planner.astar_po.reference_kernel``)
for comparison.
Run: ``python -m benchmarks.bench_astar_po``. Goal: ratio at most 1.2.
"""

from __future__ import annotations

import argparse

from benchmarks.common import best_of
from planner.astar_po import MODE_NORM, MODE_PO, criteria_layers, reference_kernel
from planner.grid import step_lengths_m
from planner.plan import plan, prepare
from planner.scenarios import load_scenario


def main() -> None:
    """Run the benchmark and print the ratios."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    for az in (70.0, 250.0):
        problem = prepare(load_scenario("mars", sun_azimuth_deg=az))
        t = {}
        for a in ("astar-norm", "astar-po"):
            plan(problem, a)
            t[a] = min(plan(problem, a).time_s for _ in range(args.repeat))
        print(f"mars az {az:5.1f}: astar-norm {t['astar-norm'] * 1e3:7.2f} ms, "
              f"astar-po {t['astar-po'] * 1e3:7.2f} ms, ratio po/norm = "
              f"{t['astar-po'] / t['astar-norm']:.2f}  (goal <= 1.2)")
        h, e, s_in, solar = criteria_layers(problem)
        args_k = (problem.tables.succ, step_lengths_m(1.0), h, e, s_in, solar, problem.start_index,
                  problem.goal_index)
        r = {}
        for name, mode in (("astar-norm", MODE_NORM), ("astar-po", MODE_PO)):
            reference_kernel(*args_k, mode, True)
            r[name], _ = best_of(lambda mode=mode, a=args_k: reference_kernel(*a, mode, True), args.repeat)
        print(f"  reference kernel: astar-norm {r['astar-norm'] * 1e3:7.2f} ms, astar-po {r['astar-po'] * 1e3:7.2f} ms"
              f"  (indexed / reference: norm {t['astar-norm'] / r['astar-norm']:.2f}, "
              f"po {t['astar-po'] / r['astar-po']:.2f})")


if __name__ == "__main__":
    main()
