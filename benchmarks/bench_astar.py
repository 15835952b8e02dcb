"""``astar`` against pyastar2d (C++), skimage's route_through_array and scipy's Dijkstra.

A 1000x1000 grid with 20 % random rocks, start top-left, goal bottom-right, unit cell cost.
All four search the same 8-connected graph (corner cutting on: none of the peers has the corner
rule); pyastar2d charges a diagonal move the cell weight (1, not sqrt 2), so its path length is
printed in its own metric. Run: ``python -m benchmarks.bench_astar`` (needs the ``bench`` extra).
Goal: ``astar`` no slower than pyastar2d.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from benchmarks.common import best_of
from planner.plan import plan, prepare
from planner.scenarios import from_arrays
from planner.terrain import random_obstacles


def main() -> None:
    """Run the benchmark and print times and ratios."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    n = args.size
    rng = np.random.default_rng(0)
    occ = random_obstacles((n, n), 0.2, rng, (0, 0), (n - 1, n - 1))
    sc = from_arrays("bench", occ, np.zeros((n, n)), slope_limit=False)
    problem = prepare(sc, corner_cutting=True)
    res = plan(problem, "astar")  # warm-up (JIT, first-call buffers)
    times: dict[str, float] = {}
    lengths: dict[str, float] = {}
    search_s: list[float] = []

    def timed_plan():  # noqa: ANN202
        r = plan(problem, "astar")
        search_s.append(r.time_s)
        return r

    times["astar"], res = best_of(timed_plan, args.repeat)
    times["astar (search only)"] = min(search_s)
    lengths["astar"] = res.paths[0].length_m

    # The same kernel on pyastar2d's metric (diagonal step = 1, Chebyshev heuristic), on the same
    # buffers (a workspace per map: repeated calls allocate nothing map-sized).
    from planner.astar import workspace

    ws = workspace(problem)
    ws.run(0, n * n - 1, np.ones(8), 1.0, 0.0)
    times["astar, unit diagonals"], (kp, kexp, _) = best_of(
        lambda: ws.run(0, n * n - 1, np.ones(8), 1.0, 0.0), args.repeat)
    lengths["astar, unit diagonals"] = float(len(kp) - 1)
    try:
        import pyastar2d

        w = np.where(occ, np.inf, 1.0).astype(np.float32)
        times["pyastar2d"], p = best_of(
            lambda: pyastar2d.astar_path(w, (0, 0), (n - 1, n - 1), allow_diagonal=True), args.repeat)
        lengths["pyastar2d"] = float(len(p) - 1)  # its own metric: every step costs 1
    except ImportError:
        print("pyastar2d not installed (pip install 'rover-pareto[bench]')")
    try:
        from skimage.graph import route_through_array

        costs = np.where(occ, np.inf, 1.0)
        times["skimage"], (path, cost) = best_of(
            lambda: route_through_array(costs, (0, 0), (n - 1, n - 1), fully_connected=True,
                                        geometric=True), max(1, args.repeat // 2))
        lengths["skimage"] = float(cost)
    except ImportError:
        print("scikit-image not installed (pip install 'rover-pareto[bench]')")

    succ = problem.tables.succ
    src = np.repeat(np.arange(n * n), 8)
    dst = succ.ravel()
    ok = dst >= 0
    graph = csr_matrix((problem.tables.length.ravel()[ok], (src[ok], dst[ok])), shape=(n * n, n * n))
    times["scipy dijkstra"], dist = best_of(
        lambda: dijkstra(graph, indices=0, min_only=True), max(1, args.repeat // 2))
    lengths["scipy dijkstra"] = float(dist[n * n - 1])

    print(f"{n}x{n} grid, 20% rocks, 8-connected, start (0,0) goal ({n - 1},{n - 1})")
    print(f"  astar expansions: {res.expansions} (sqrt 2 diagonals), {kexp} (unit diagonals)")
    for name, t in times.items():
        print(f"  {name:22s} {t * 1e3:9.1f} ms   length {lengths.get(name, lengths['astar']):9.2f}")
    base = times["astar"]
    print("  (lengths: metres with diagonal = sqrt 2, except the unit-diagonal rows: steps)")
    if "pyastar2d" in times:
        r = times["pyastar2d"] / times["astar, unit diagonals"]
        print(f"  ratio pyastar2d / astar on pyastar2d's metric = {r:6.2f}  (>1: astar is faster)")
    for name in ("pyastar2d", "skimage", "scipy dijkstra"):
        if name in times:
            print(f"  ratio {name} / astar = {times[name] / base:6.2f}  (>1: astar is faster)")


if __name__ == "__main__":
    main()
