"""Acceptance check of the heading-aware search (issue 10), before (cell states) and after (lattice).

On ``mars`` (sun azimuth 70 and 250 deg, rock layouts 0-4) and ``paper-sim:0..79``, for the
``(length, energy)`` front of ``pareto`` with cell states (``heading=False``: the energy objective
leaves the turns out, as before) and with the heading lattice (the default), counts

* fronts where some path's objective energy differs from its ``energy_j`` metric (relative 1e-9);
* fronts where a path dominates another in ``(length_m, energy_j)`` (front tolerance);
* maps where a single-path algorithm (``astar``, ``astar-norm``, ``astar-po``, ``astar-po-matlab``)
  spends less ``energy_j`` than every front path;
* (lattice only) maps where ``astar --cost energy`` does not reach the front's smallest ``energy_j``.

It also prints the median and largest share of turning in the front paths' ``energy_j`` and the
total search times. Exit status 0 when every "after" count is 0.

Run: ``python benchmarks/acceptance_heading.py [--json FILE]``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from planner.objectives import move_energy_j, path_moves_costs
from planner.pareto import dominates
from planner.plan import SINGLE_PATH_ALGORITHMS, SearchProblem, plan, prepare
from planner.scenarios import load_scenario

REL = 1e-9


def maps() -> list[tuple[str, Any]]:
    """The acceptance maps: (label, scenario)."""
    out = [(f"mars:sun{az}:seed{k}", load_scenario("mars", seed=k, sun_azimuth_deg=az))
           for az, k in itertools.product((70.0, 250.0), range(5))]
    out += [(f"paper-sim:{i}", load_scenario(f"paper-sim:{i}")) for i in range(80)]
    return out


def _turn_share(problem: SearchProblem, cells: np.ndarray, energy_j: float) -> float:
    sc = problem.scenario
    moves = path_moves_costs(cells, sc.costmap, sc.rover, None, sc.gravity_mps2)
    move_only = float(np.sum(move_energy_j(moves.length_m, moves.dz_m, sc.rover, sc.gravity_mps2)))
    return (energy_j - move_only) / energy_j if energy_j > 0 else 0.0


def check_map(problem: SearchProblem, singles: dict[str, float], heading: bool) -> dict[str, Any]:
    """Counts for one map and one kind of search (see the module docstring)."""
    res = plan(problem, "pareto", objectives=("length", "energy"), heading=heading)
    vec = np.array(res.extra["front_objectives"]).reshape(-1, 2)
    tol = np.array(res.extra["tolerance"])
    points = np.array([[p.length_m, p.energy_j] for p in res.paths]).reshape(-1, 2)
    mismatch = bool(np.any(np.abs(vec[:, 1] - points[:, 1]) > REL * np.maximum(1.0, np.abs(points[:, 1]))))
    dominated = any(dominates(points[i], points[j], tol) for i, j in itertools.permutations(range(len(points)), 2))
    best = float(points[:, 1].min())
    beaten_by = sorted(a for a, e in singles.items() if e < best - tol[1])
    shares = [_turn_share(problem, np.array(p.cells), p.energy_j) for p in res.paths]
    return {"paths": len(points), "energy_mismatch": mismatch, "dominated_pair": dominated,
            "single_beats_front": beaten_by, "min_energy_j": best, "time_s": res.time_s,
            "labels_expanded": res.extra["labels_expanded"], "turn_share_median": float(np.median(shares))}


def run() -> dict[str, Any]:
    """Every map, both searches; a JSON-ready dict."""
    rows = []
    for label, sc in maps():
        problem = prepare(sc)
        singles = {a: plan(problem, a).paths[0].energy_j for a in SINGLE_PATH_ALGORITHMS}
        before = check_map(problem, singles, heading=False)
        after = check_map(problem, singles, heading=True)
        energy = plan(problem, "astar", cost="energy").paths[0].energy_j
        after["astar_cost_energy_j"] = energy
        after["astar_cost_energy_off_front"] = bool(abs(energy - after["min_energy_j"])
                                                    > REL * max(1.0, after["min_energy_j"]))
        rows.append({"map": label, "before": before, "after": after})
    return {"maps": rows}


def summary(result: dict[str, Any]) -> tuple[str, bool]:
    """Plain-text counts per map family and whether every "after" count is 0."""
    lines = []
    ok = True
    for family in ("mars", "paper-sim"):
        rows = [r for r in result["maps"] if r["map"].startswith(family)]
        lines.append(f"{family}: {len(rows)} maps")
        for kind in ("before", "after"):
            rs = [r[kind] for r in rows]
            counts = {
                "objective energy != energy_j": sum(x["energy_mismatch"] for x in rs),
                "front path dominated in (length_m, energy_j)": sum(x["dominated_pair"] for x in rs),
                "single path spends less energy_j than the front": sum(bool(x["single_beats_front"]) for x in rs),
            }
            if kind == "after":
                counts["astar --cost energy off the front's smallest energy_j"] = sum(
                    x["astar_cost_energy_off_front"] for x in rs)
                ok &= not any(counts.values())
            share = np.array([x["turn_share_median"] for x in rs])
            lines.append(f"  {kind:6} (" + ("heading lattice" if kind == "after" else "cell states, turns left out")
                         + f"): search {sum(x['time_s'] for x in rs):.3f} s, "
                         f"{sum(x['labels_expanded'] for x in rs):,} labels expanded, "
                         f"front paths {sum(x['paths'] for x in rs)}, turn share of energy_j median "
                         f"{np.median(share):.0%} (max {share.max():.0%})")
            for what, n in counts.items():
                lines.append(f"    {what:56} {n:3d} / {len(rs)}")
    return "\n".join(lines), ok


def main() -> int:
    """Command line of the acceptance check."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=None, help="also write the per-map numbers to this file")
    args = ap.parse_args()
    t0 = time.perf_counter()
    result = run()
    result["wall_s"] = time.perf_counter() - t0
    text, ok = summary(result)
    sys.stdout.write(text + f"\nwall {result['wall_s']:.1f} s; acceptance {'met' if ok else 'NOT met'}\n")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
