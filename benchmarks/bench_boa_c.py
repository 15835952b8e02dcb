"""``pareto`` (length, climb) against the authors' C BOA* (Hernandez et al., ICAPS 2020) on the same graphs.

Both searches run on the cell graph of each map (the successor table of :class:`planner.objectives.MoveTables`)
with the move costs rounded to millimetres (integers, as the C code needs), so both return the same
front; the script checks that the numbers of front paths agree. Times: the C program's own runtime
(two backward Dijkstras and BOA*, file reading excluded: it builds its successor and predecessor
tables while reading) against ``pareto``'s heuristics and search on the same rounded costs
(:func:`planner.bare_front.front_on_graph`: tolerances, the reversed graph, both Dijkstras, BOA* and
the cost vectors; JIT compilation excluded; every run starts without the per-problem cache), best
of ``--repeat`` each, the two programs alternating. Each round runs ``pareto`` twice: the C program
starts its clock with the graph it has just read in the cache, so the ratio uses ``pareto``'s second
run (the graph in cache too); the first, right after the C program ran (``cold s``), is printed
beside it. Also printed: the plain ``search``
time on the map's own float costs, and peak memory (the child's max RSS for C; the kernel's
arrays for ``pareto``).

Maps: ``mars`` (100x100), the 300x300 benchmark map of :mod:`bench_pareto`, and the issue's
1000x1000 map (``--big``: ``rng(1).random((1000, 1000)) < 0.2``, corners free, elevation
``2 sin(x/37) + 1.5 cos(y/53)``, written with :func:`write_big_map`).

The C code is not part of this repository: build its ``boa`` program from the authors' repository
(``jorgebaier/BOAstar``) in a folder outside this one and pass it with ``--boa``. Without it, the
issue's reference numbers (``REFERENCE``) are printed instead of measured ones.

Run: ``python benchmarks/bench_boa_c.py --boa /path/to/boa [--repeat 3] [--big] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_pareto import bench_map  # noqa: E402

from planner.bare_front import front_on_graph  # noqa: E402
from planner.mosearch import search  # noqa: E402
from planner.plan import prepare  # noqa: E402
from planner.scenarios import Scenario, load_scenario  # noqa: E402

NAMES = ("length", "climb")
#: The issue's measurements of the C code (search time in seconds, front paths), used without ``--boa``:
#: 0.09 ms per front path on ``mars`` (18 paths with millimetre costs); no front sizes are checked.
REFERENCE = {"mars": (0.09e-3 * 18, None), "bench300": (None, None), "big1000": (None, None)}


def write_big_map(path: Path) -> Path:
    """The issue's 1000x1000 map as an ``.npz`` file (see the module docstring)."""
    occ = np.random.default_rng(1).random((1000, 1000)) < 0.2
    occ[0, 0] = occ[-1, -1] = occ[0, -1] = occ[-1, 0] = False
    y, x = np.mgrid[0:1000, 0:1000].astype(float)
    elev = 2 * np.sin(x / 37) + 1.5 * np.cos(y / 53)
    np.savez(path, occupancy=occ, elevation=elev, cell_size_m=1.0)
    return path


def rounded_graph(scenario: Scenario) -> tuple[Any, np.ndarray, list[np.ndarray], int, int]:
    """The problem, its successor table and the (length, climb) move costs rounded to millimetres."""
    problem = prepare(scenario)
    succ = np.array(problem.tables.succ, dtype=np.int32)
    costs = [np.rint(np.asarray(problem.tables.objective(n), dtype=float) * 1000.0) for n in NAMES]
    for c in costs:
        c[succ < 0] = 0.0
    return problem, succ, costs, problem.start_index, problem.goal_index


def write_dimacs(path: Path, succ: np.ndarray, costs: list[np.ndarray]) -> None:
    """The graph in the C code's format: ``n m`` then one ``from to cost1 cost2`` line per arc (1-based)."""
    src, k = np.nonzero(succ >= 0)
    rows = np.column_stack([src + 1, succ[src, k] + 1, costs[0][src, k], costs[1][src, k]]).astype(np.int64)
    with open(path, "w") as fh:
        fh.write(f"{succ.shape[0]} {len(rows)}\n")
        np.savetxt(fh, rows, fmt="%d")


def run_c(boa: Path, graph: Path, start: int, goal: int) -> dict[str, Any]:
    """One run of the C program: its own runtime, front size, labels and the children's peak RSS."""
    proc = subprocess.run([str(boa), str(graph), str(start + 1), str(goal + 1)], capture_output=True,
                          text=True, check=True)
    fields = proc.stdout.strip().splitlines()[-1].split(";")
    rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
    return {"c_s": float(fields[3]) / 1e3, "c_paths": int(fields[2]), "c_generated": int(fields[4]),
            "c_max_rss_bytes": rss}


def run_ours(succ: np.ndarray, costs: list[np.ndarray], start: int, goal: int, shape: tuple[int, int]
             ) -> dict[str, Any]:
    """One run of ``pareto``'s heuristics and search on the rounded graph (compiled beforehand)."""
    t0 = time.perf_counter()
    res = front_on_graph(succ, costs, start, goal, shape=shape)
    return {"pareto_s": time.perf_counter() - t0, "pareto_paths": len(res["vectors"]),
            "labels_generated": res["generated"], "open_peak": res["open_peak"],
            "kernel_bytes": res["kernel_bytes"]}


def measure(name: str, scenario: Scenario, boa: Path | None, repeat: int, tmp: Path) -> dict[str, Any]:
    """Both searches on one map, alternating, best of ``repeat`` each."""
    problem, succ, costs, start, goal = rounded_graph(scenario)
    shape = problem.scenario.costmap.shape
    front_on_graph(succ[:4].clip(-1, 3), [c[:4] for c in costs], 0, 3)  # compiled outside the clock
    graph = tmp / f"{name}.txt"
    if boa is not None:
        write_dimacs(graph, succ, costs)
    row: dict[str, Any] = {}
    for _ in range(repeat):
        cold = run_ours(succ, costs, start, goal, shape)["pareto_s"]  # right after the C program ran
        ours = run_ours(succ, costs, start, goal, shape)  # the graph in cache, as C's just-read graph is
        row["pareto_cold_s"] = min(cold, row.get("pareto_cold_s", np.inf))
        ours["pareto_s"] = min(ours["pareto_s"], row.get("pareto_s", np.inf))
        row.update(ours)
        if boa is not None:
            c = run_c(boa, graph, start, goal)
            c["c_s"] = min(c["c_s"], row.get("c_s", np.inf))
            row.update(c)
    if boa is None:
        row["c_s"], row["c_paths"] = REFERENCE[name]
        row["c_reference"] = True
    else:
        graph.unlink()
    row["search_float_s"] = min(search(problem, NAMES).time_s for _ in range(min(repeat, 3)))
    if row.get("c_paths") is not None:
        assert row["c_paths"] == row["pareto_paths"], f"{name}: fronts differ ({row})"
    row["ratio"] = row["pareto_s"] / row["c_s"] if row.get("c_s") else None
    return row


def run(boa: Path | None, repeat: int, big: bool, seed: int) -> dict[str, Any]:
    """Every measurement, as a JSON-ready dict."""
    maps: dict[str, Any] = {"mars": lambda: load_scenario("mars"), "bench300": lambda: bench_map(seed)}
    tmp = Path(tempfile.mkdtemp(prefix="bench_boa_c_"))
    if big:
        maps["big1000"] = lambda: load_scenario(str(write_big_map(tmp / "big1000.npz")))
    out: dict[str, Any] = {}
    for name, make in maps.items():
        reps = 1 if name == "big1000" else repeat * (5 if name == "mars" else 1)
        out[name] = measure(name, make(), boa, reps, tmp)
    return out


def report(result: dict[str, Any]) -> str:
    """Plain-text table of :func:`run`'s result (ratio = pareto time / C time: below 1 is faster)."""
    lines = [f"{'map':9} {'paths':>6} {'labels':>12} {'pareto s':>10} {'cold s':>10} {'C s':>10} {'ratio':>6} "
             f"{'pareto MB':>10} {'C MB':>8} {'float s':>9}"]
    for name, r in result.items():
        c_s = f"{r['c_s']:10.5f}" if r.get("c_s") else f"{'-':>10}"
        ratio = f"{r['ratio']:6.2f}" if r.get("ratio") else f"{'-':>6}"
        c_mb = f"{r['c_max_rss_bytes'] / 1e6:8.0f}" if "c_max_rss_bytes" in r else f"{'-':>8}"
        lines.append(f"{name:9} {r['pareto_paths']:6d} {r['labels_generated']:12,d} {r['pareto_s']:10.5f} "
                     f"{r['pareto_cold_s']:10.5f} {c_s} "
                     f"{ratio} {r['kernel_bytes'] / 1e6:10.1f} {c_mb} {r['search_float_s']:9.5f}")
    return "\n".join(lines)


def main() -> int:
    """Command line of the benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--boa", type=Path, default=None, help="the C code's boa program (built outside this repository)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs of each search, alternating (best time kept; 5x on mars, 1 on 1000x1000)")
    ap.add_argument("--big", action="store_true", help="also the 1000x1000 map (minutes, several GB)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the 300x300 map")
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers to this file")
    args = ap.parse_args()
    result = run(args.boa, args.repeat, args.big, args.seed)
    sys.stdout.write(report(result) + "\n")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
