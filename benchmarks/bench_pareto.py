"""Benchmark of ``pareto`` against the plain-Python BOA* peer, on ``mars`` and a 300x300 map, and
of the heading-aware search against the cell-level one.

For each map and each objective pair, (length, climb) and (length, energy), both searches run in
the same process on the same cell graph (``heading=False``: the same successor and move cost
tables, the same tolerance; energy without turns);
the fronts must be identical (same number of paths, cost vectors equal within the tolerance) and
the ratio peer time / ``pareto`` time is printed. Both times include the backward Dijkstra
heuristics; ``pareto``'s excludes JIT compilation (warmed first) and is the best of ``--repeat``
runs (each without the per-problem cache), the peer runs once. Also printed: time per front
path over one ``astar`` search on the same map, and the 3-objective search on ``mars``.

Heading lattice: (length, energy) with the turns in the objective (``heading=True``, the default
for energy; lattice heuristic and cell-level heuristic) against the cell-level search, time
(best of ``--repeat``, graph building included) and labels, with their ratios; the issue's goal
is at most 4x the cell-level time.

The 300x300 map: 1 m cells, a spectral terrain (Hurst 0.8) scaled to 100 m of relief, 20 % random
obstacles (a layout that connects the corners), start (0, 0), goal (299, 299), no slope limit.

Run: ``python benchmarks/bench_pareto.py [--seed 0] [--repeat 3] [--json FILE] [--big3]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from boa_peer import boa_peer  # noqa: E402

from planner.mosearch import clear_cache, search, tolerances  # noqa: E402
from planner.pareto import nondominated_mask  # noqa: E402
from planner.plan import SearchProblem, plan, prepare  # noqa: E402
from planner.scenarios import Scenario, from_arrays, load_scenario  # noqa: E402
from planner.terrain import random_obstacles, spectral_terrain  # noqa: E402

PAIRS = (("length", "climb"), ("length", "energy"))
TRIPLES = (("length", "energy", "climb"), ("length", "energy", "solar"), ("length", "climb", "solar"))


def bench_map(seed: int = 0, size: int = 300, relief_m: float = 100.0, obstacles: float = 0.2) -> Scenario:
    """The benchmark map (see the module docstring)."""
    rng = np.random.default_rng(seed)
    elev = spectral_terrain((size, size), hurst=0.8, rng=rng) * relief_m
    occ = random_obstacles((size, size), obstacles, rng, (0, 0), (size - 1, size - 1))
    return from_arrays(f"bench{size}:{seed}", occ, elev, 1.0, slope_limit=False)


def _best_time(problem: SearchProblem, names: tuple[str, ...], repeat: int,
               epsilon: float | None = None, **options: Any) -> tuple[Any, float]:
    out = None
    best = np.inf
    for _ in range(repeat):
        clear_cache(problem)  # every run builds its graph and heuristics, as the peer does
        out = search(problem, names, epsilon=epsilon, **options)
        best = min(best, out.time_s)
    return out, best


def compare_heading(problem: SearchProblem, repeat: int) -> list[dict[str, Any]]:
    """(length, energy) on the heading lattice (two heuristics) against the cell-level search."""
    names = ("length", "energy")
    cell, t_cell = _best_time(problem, names, repeat, heading=False)
    rows = []
    for heuristic in ("lattice", "cell"):
        lat, t_lat = _best_time(problem, names, repeat, heading=True, heuristic=heuristic)
        rows.append({
            "heuristic": heuristic, "cell_s": t_cell, "lattice_s": t_lat, "time_ratio": t_lat / t_cell,
            "cell_states": cell.extra["states"], "lattice_states": lat.extra["states"],
            "cell_labels_expanded": cell.extra["labels_expanded"],
            "lattice_labels_expanded": lat.extra["labels_expanded"],
            "cell_labels_generated": cell.extra["labels_generated"],
            "lattice_labels_generated": lat.extra["labels_generated"],
            "labels_ratio": lat.extra["labels_expanded"] / max(cell.extra["labels_expanded"], 1),
            "cell_front_paths": len(cell.paths), "lattice_front_paths": len(lat.paths),
            "lattice_heuristic_s": lat.extra["heuristic_time_s"], "lattice_graph_s": lat.extra["graph_time_s"],
        })
    return rows


def many_objectives(problem: SearchProblem, names: tuple[str, ...], repeat: int, astar_s: float,
                    epsilon: float | None = None) -> dict[str, Any]:
    """``pareto`` alone (no peer) on three or more objectives."""
    res, t = _best_time(problem, names, repeat, epsilon)
    return {"objectives": list(names), "epsilon": epsilon or 0.0, "front_paths": len(res.paths), "pareto_s": t,
            "labels_expanded": res.extra["labels_expanded"], "labels_generated": res.extra["labels_generated"],
            "per_path_over_astar": (t / max(len(res.paths), 1)) / astar_s}


def compare_pair(problem: SearchProblem, names: tuple[str, str], repeat: int, astar_s: float) -> dict[str, Any]:
    """``pareto`` vs the peer on one objective pair; raises AssertionError if the fronts differ."""
    out, t_ours = _best_time(problem, names, repeat, heading=False)
    succ = np.array(problem.tables.succ)
    costs = [np.array(problem.tables.objective(n)) for n in names]
    tol = tolerances(costs, succ, problem.scenario.costmap.shape)
    peer_costs, peer_paths, t_peer = boa_peer(succ, costs[0], costs[1], problem.start_index, problem.goal_index,
                                              tol[1])
    peer = np.array(peer_costs).reshape(-1, 2)
    raw_peer = len(peer)
    peer = peer[nondominated_mask(peer, tol)]
    peer = peer[np.lexsort(peer.T[::-1])]
    ours = np.array(out.extra["front_objectives"]).reshape(-1, 2)
    identical = ours.shape == peer.shape and bool(np.all(np.abs(ours - peer) <= tol))
    assert identical, f"fronts differ: pareto {len(ours)} paths, peer {len(peer)}"
    return {
        "objectives": list(names),
        "front_paths": len(ours),
        "raw_solutions_peer": raw_peer,
        "labels_expanded": out.extra["labels_expanded"],
        "labels_generated": out.extra["labels_generated"],
        "pareto_s": t_ours,
        "peer_s": t_peer,
        "ratio": t_peer / t_ours,
        "identical": identical,
        "per_path_over_astar": (t_ours / max(len(ours), 1)) / astar_s,
    }


def astar_time(problem: SearchProblem, repeat: int) -> float:
    """Best-of-``repeat`` time of one ``astar`` search (after a warm-up run)."""
    plan(problem, "astar")
    return min(plan(problem, "astar").time_s for _ in range(repeat))


def run(seed: int, repeat: int, big3: bool = False) -> dict[str, Any]:
    """Every measurement (``big3``: also three objectives on the 300x300 map); a JSON-ready dict."""
    out: dict[str, Any] = {"maps": {}}
    maps = {"mars": load_scenario("mars"), "bench300": bench_map(seed)}
    for name, sc in maps.items():
        problem = prepare(sc)
        search(problem, PAIRS[0])  # warm the kernels (JIT cache) outside the timings
        t_astar = astar_time(problem, repeat)
        rows = [compare_pair(problem, pair, repeat, t_astar) for pair in PAIRS]
        entry: dict[str, Any] = {"astar_s": t_astar, "pairs": rows, "heading": compare_heading(problem, repeat)}
        if name == "mars":
            entry["triples"] = [many_objectives(problem, names, repeat, t_astar) for names in TRIPLES]
        elif big3:
            entry["triples"] = [many_objectives(problem, TRIPLES[0], 1, t_astar, eps) for eps in (None, 0.01)]
        out["maps"][name] = entry
    return out


def report(result: dict[str, Any]) -> str:
    """Plain-text table of :func:`run`'s result."""
    lines = [f"{'map':9} {'objectives':24} {'paths':>6} {'labels exp.':>12} {'pareto s':>9} {'peer s':>8} "
             f"{'ratio':>6} {'same':>5} {'per path / astar':>16}"]
    for name, entry in result["maps"].items():
        for r in entry["pairs"]:
            lines.append(f"{name:9} {','.join(r['objectives']):24} {r['front_paths']:6d} {r['labels_expanded']:12,d} "
                         f"{r['pareto_s']:9.4f} {r['peer_s']:8.3f} {r['ratio']:6.1f} {str(r['identical']):>5} "
                         f"{r['per_path_over_astar']:16.2f}")
        for r in entry.get("triples", []):
            objs = ",".join(r["objectives"]) + (f" eps {r['epsilon']:g}" if r["epsilon"] else "")
            lines.append(f"{name:9} {objs:24} {r['front_paths']:6d} {r['labels_expanded']:12,d} "
                         f"{r['pareto_s']:9.4f} {'-':>8} {'-':>6} {'-':>5} {r['per_path_over_astar']:16.2f}")
        lines.append(f"{name:9} astar: {entry['astar_s'] * 1e3:.3f} ms")
    lines.append("")
    lines.append(f"{'map':9} {'length,energy':22} {'states':>15} {'labels exp.':>21} {'x':>5} "
                 f"{'time s':>15} {'x':>5} {'front':>7}")
    for name, entry in result["maps"].items():
        for r in entry["heading"]:
            lines.append(f"{name:9} {'lattice (h ' + r['heuristic'] + ')':22} "
                         f"{r['cell_states']:>7,d}>{r['lattice_states']:<7,d} "
                         f"{r['cell_labels_expanded']:>10,d}>{r['lattice_labels_expanded']:<10,d} "
                         f"{r['labels_ratio']:5.2f} "
                         f"{r['cell_s']:7.4f}>{r['lattice_s']:<7.4f} {r['time_ratio']:5.2f} "
                         f"{r['cell_front_paths']:>3d}>{r['lattice_front_paths']:<3d}")
    return "\n".join(lines)


def main() -> int:
    """Command line of the benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="seed of the 300x300 map")
    ap.add_argument("--repeat", type=int, default=3, help="runs of pareto and astar (best time kept)")
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers to this file")
    ap.add_argument("--big3", action="store_true",
                    help="also (length, energy, climb) on the 300x300 map, exact and epsilon 0.01 (minutes)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    result = run(args.seed, args.repeat, args.big3)
    result["wall_s"] = time.perf_counter() - t0
    sys.stdout.write(report(result) + "\n")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
