"""``astar-po`` as the planner runs it (the box kernel of :mod:`planner.po_box` while at most
:data:`planner.po_flat.BOX_UNTIL` cells are open, then the front kernel) against the front kernel from
the start (``box_until=0``, the peer): the same searches, so the same expansions and paths (checked).

Cases: ``mars`` at sun azimuth 70 and 250 (best of ``--repeat``, alternating), mars-like maps of
``--sizes`` cells a side (the generator of ``mars``, scaled; best of ``--repeat-big``), and the first
``--goal-expansions`` of the 1000x1000 goal map of :mod:`benchmarks.bench_scale` (single runs) for
each hand-over size in ``--until`` (0 is the peer). Prints times and each ratio to the peer.

Run: ``python -m benchmarks.bench_box [--sizes 150 250 500] [--goal-expansions 5000000] [--until 0 2048]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.bench_scale import _goal_inputs
from benchmarks.common import best_of_alternating
from planner.astar_po import MODE_NORM, MODE_PO, kernel_inputs
from planner.plan import prepare
from planner.po_flat import BOX_UNTIL, FlatSearch
from planner.scenarios import load_scenario, mars


def _compare(name: str, args: tuple, repeat: int) -> None:
    fns = {"norm": lambda: FlatSearch(*args, MODE_NORM).run_to_end(),
           "front": lambda: FlatSearch(*args, MODE_PO, box_until=0).run_to_end(),
           "planner": lambda: FlatSearch(*args, MODE_PO).run_to_end()}
    t, out = best_of_alternating(fns, repeat)
    same = out["front"][1] == out["planner"][1] and np.array_equal(out["front"][0], out["planner"][0])
    print(f"{name:14s} {out['planner'][1]:>10,} exp  front {t['front'] * 1e3:9.2f} ms  planner "
          f"{t['planner'] * 1e3:9.2f} ms  planner/front {t['planner'] / t['front']:.2f}  "
          f"(astar-norm {t['norm'] * 1e3:8.2f} ms: po/norm front {t['front'] / t['norm']:.2f}, planner "
          f"{t['planner'] / t['norm']:.2f})  same search: {same}", flush=True)


def main() -> None:
    """Run the cases and print the ratios."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[150, 250, 500])
    ap.add_argument("--repeat", type=int, default=21)
    ap.add_argument("--repeat-big", type=int, default=2)
    ap.add_argument("--goal-expansions", type=int, default=5_000_000)
    ap.add_argument("--until", type=int, nargs="*", default=[0, BOX_UNTIL])
    args = ap.parse_args()
    for az in (70.0, 250.0):
        a = kernel_inputs(prepare(load_scenario("mars", sun_azimuth_deg=az)))
        _compare(f"mars {az:g}", a, args.repeat)
    for n in args.sizes:
        _compare(f"mars {n}x{n}", kernel_inputs(prepare(mars(shape=(n, n)))), args.repeat_big)
    if args.goal_expansions > 0 and args.until:
        goal = _goal_inputs()
        FlatSearch(*goal, MODE_PO, box_until=8).advance(1000)  # both kernels compiled outside the clock
        times = {}
        for until in args.until:
            run = FlatSearch(*goal, MODE_PO, box_until=until)
            t0 = time.perf_counter()
            run.advance(args.goal_expansions)
            times[until] = time.perf_counter() - t0
            peer = times.get(args.until[0], times[until])
            print(f"goal map, first {args.goal_expansions:,} expansions, box_until {until:>6}: {times[until]:7.2f} s, "
                  f"{times[until] / peer:.2f} of box_until {args.until[0]}; handed over: {run.box_until == 0}",
                  flush=True)


if __name__ == "__main__":
    main()
