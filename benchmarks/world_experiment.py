"""The world is not the map, measured: ``mars`` driven through hidden ground truths, with and without
replanning, every algorithm on the same worlds; and the rock abundance ``k`` against reachability.

    python -m benchmarks.world_experiment [--seeds 10] [--out logs/world-experiment.json]
    python -m benchmarks.world_experiment --k-study [--seeds 10] [--no-drive]

The map is ``mars`` (seed 0); world seeds ``0 .. seeds-1`` draw the DEM error, roughness and hidden
rocks. Per algorithm and mode it prints the reach rate, hazard contacts, replans per drive, the
distance and simulated electrical energy over the omniscient plan (reached drives), the planned
energy's error against simulation and its split into map and model error. ``--k-study`` prints,
per ``k``, hidden hazard rocks per 100 m2, the share of world seeds whose goal stays reachable
once every hazard is known (omniscient), and the reach rate of ``astar`` with replanning.
"""

from __future__ import annotations

import argparse
import collections
import json
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from planner.scenarios import load_scenario
from planner.terrain import free_cells_connected
from sim.experiments.pipeline import RunConfig, run_pipeline, true_costmap
from sim.world.rocks import hazard_cells, hazard_rocks_per_100m2
from sim.world.truth import WorldParams, build_ground_truth

ALGORITHMS = ("astar", "astar-norm", "astar-po", "pareto")


def drive(seed: int, replan: bool, algorithms: tuple[str, ...], k: float | None = None,
          max_paths: int = 2) -> list[dict[str, Any]]:
    """Every algorithm's episodes on world ``seed`` (``mars``, map seed 0), as JSON-ready dicts."""
    sc = load_scenario("mars")
    world = WorldParams.mars() if k is None else WorldParams.mars(rock_k=k)
    config = RunConfig(algorithms, {"pareto": {"objectives": ("length", "energy")}}, world=world, world_seed=seed,
                       replan=replan, jobs=2, judge=False, max_paths=max_paths)
    out = run_pipeline(sc, config)
    rows = []
    for c in out.comparisons:
        t = c.trace
        w = c.world_dict()
        rows.append({"seed": seed, "replan": replan, "algorithm": c.algorithm, "path_index": c.path_index,
                     "outcome": t.outcome, "reason": t.reason, "distance_m": t.distance_m,
                     "electrical_energy_j": t.electrical_energy_j, "planned_energy_j": c.planned.energy_j,
                     "true_energy_j": None if c.true_cost is None else c.true_cost.energy_j,
                     "energy_rel": c.energy_rel_error, "energy_rel_map": c.error_split[0],
                     "energy_rel_model": c.error_split[1], "hazard_contacts": t.extras.get("hazard_contacts"),
                     "replans": t.extras.get("replans"), "replan_time_s": t.extras.get("replan_time_s"),
                     "overhead": w.get("overhead"), "omniscient_found": w.get("omniscient", {}).get("found")})
    return rows


def _median(values: list[float]) -> str:
    values = [v for v in values if v is not None]
    return "-" if not values else f"{statistics.median(values):+.1%}"


def table(rows: list[dict[str, Any]]) -> str:
    """A markdown table per algorithm and mode (the README's), then the overheads and errors of the
    drives that reached the goal, and the map error of every drive's plan."""
    lines = ["| algorithm | replanning | drives | reached | outcomes | distance driven, median (max) | "
             "hazard contacts, total (drives with any) | replans per drive |",
             "|---|---|---|---|---|---|---|---|"]
    reached_lines = []
    for alg in ALGORITHMS:
        for mode in (True, False):
            sel = [r for r in rows if r["algorithm"] == alg and r["replan"] == mode]
            if not sel:
                continue
            outcomes = collections.Counter(r["outcome"] for r in sel)
            dist = [r["distance_m"] for r in sel]
            hz = [r["hazard_contacts"] or 0 for r in sel]
            reached = [r for r in sel if r["outcome"] == "reached"]
            lines.append(
                f"| `{alg}` | {'yes' if mode else 'no'} | {len(sel)} | {len(reached)} | "
                f"{', '.join(f'{n} {o}' for o, n in outcomes.most_common())} | "
                f"{statistics.median(dist):.0f} m ({max(dist):.0f}) | {sum(hz)} ({sum(1 for h in hz if h)}) | "
                f"{statistics.mean(r['replans'] or 0 for r in sel):.1f} |")
            if reached:
                reached_lines.append(
                    f"{alg}, replanning {'yes' if mode else 'no'}: {len(reached)} reached; over the omniscient plan "
                    f"distance {_median([r['overhead']['distance_rel'] for r in reached if r['overhead']])}, energy "
                    f"{_median([r['overhead']['energy_rel'] for r in reached if r['overhead']])}; energy error "
                    f"{_median([r['energy_rel'] for r in reached])} (map "
                    f"{_median([r['energy_rel_map'] for r in reached])}, model "
                    f"{_median([r['energy_rel_model'] for r in reached])})")
    lines += ["", *reached_lines] if reached_lines else ["", "no drive reached the goal"]
    worlds = {r["seed"]: r["omniscient_found"] for r in rows if r["algorithm"] == "astar"}
    lines.append(f"the omniscient astar plan exists on {sum(bool(v) for v in worlds.values())} of {len(worlds)} worlds")
    errors = [_map_error(r) for r in rows]
    errors = [e for e in errors if e is not None]
    if errors:
        lines.append("")
        lines.append(f"map error of the planned energy ((planned - same path on the true ground) / true), all "
                     f"{len(errors)} drives: median {statistics.median(errors):+.1%}, {min(errors):+.1%} to "
                     f"{max(errors):+.1%}")
    return "\n".join(lines)


def _map_error(row: dict[str, Any]) -> float | None:
    """``(planned - true-ground prediction) / true-ground prediction`` of a row's cell path."""
    true = row.get("true_energy_j")
    if true is None and row.get("energy_rel_map") is not None:  # files written before true_energy_j
        true = row["planned_energy_j"] - row["energy_rel_map"] * row["electrical_energy_j"]
    return None if not true else (row["planned_energy_j"] - true) / true


def k_study(seeds: int, drive_too: bool = True, ks: tuple[float, ...] = (0.02, 0.05, 0.07, 0.1)) -> str:
    sc = load_scenario("mars")
    lines = ["| k | hazard rocks / 100 m2 | reachable once hazards are known | astar with replanning: reached |",
             "|---|---|---|---|"]
    for k in ks:
        dens, conn, reached = [], 0, 0
        for seed in range(seeds):
            truth = build_ground_truth(sc, WorldParams.mars(rock_k=k), seed)
            dens.append(hazard_rocks_per_100m2(truth))
            conn += free_cells_connected(true_costmap(sc, truth).passable & ~hazard_cells(truth), sc.start, sc.goal)
            if drive_too:
                reached += sum(r["outcome"] == "reached" for r in drive(seed, True, ("astar",), k=k))
        lines.append(f"| {k} | {np.mean(dens):.1f} | {conn}/{seeds} | {f'{reached}/{seeds}' if drive_too else '-'} |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--k-study", action="store_true")
    ap.add_argument("--no-drive", action="store_true", help="--k-study: reachability only, no MuJoCo drives")
    ap.add_argument("--start-seed", type=int, default=0, help="resume: keep the --out file's rows of earlier seeds")
    ap.add_argument("--out", type=Path, default=Path("logs/world-experiment.json"))
    ap.add_argument("--table", type=Path, default=None, help="print the table of an earlier --out file and exit")
    args = ap.parse_args()
    t0 = time.perf_counter()
    if args.table is not None:
        print(table(json.loads(args.table.read_text())))
        return 0
    if args.k_study:
        print(k_study(args.seeds, drive_too=not args.no_drive,
                      ks=(0.01, 0.02, 0.05, 0.07, 0.1) if args.no_drive else (0.02, 0.05, 0.07, 0.1)))
    else:
        rows = []
        if args.start_seed and args.out.is_file():
            rows = [r for r in json.loads(args.out.read_text()) if r["seed"] < args.start_seed]
        for seed in range(args.start_seed, args.seeds):
            for replan in (True, False):
                rows += drive(seed, replan, ALGORITHMS)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps(rows, indent=1, default=float))  # kept if the run is cut short
            print(f"world seed {seed} done ({time.perf_counter() - t0:.0f} s)", flush=True)
        print(table(rows))
    print(f"({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
