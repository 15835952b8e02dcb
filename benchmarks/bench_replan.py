"""Replanning through :class:`planner.replan.Replanner` on the ``mars`` scenario.

The ground truth is the orbital map plus hidden rocks on a random ``--hidden`` share (3 %) of the
cells the map calls passable (never the start or goal; redrawn until the truth still connects
them). The rover sees the truth within ``--radius`` (5) cells: it looks, then walks its path one
cell per step and looks again. When the rest of its path is blocked on the belief
(:func:`planner.replan.remaining_blocked`, corner rule on) it replans from its current cell with
an ``astar`` Replanner (incremental D* Lite), and the same replan (same cell, same belief) is
solved from scratch by ``plan_with_obstacles(..., "astar")``: lengths must agree, and the
expansions and search times over the same replans are compared (goal: >= 5x fewer expansions).
The recorded replans are then replayed through ``astar-norm``, ``astar-po`` and ``pareto``
Replanners (tables cached, and rebuilt every time with ``cache=False``) for their per-replan
times. Times are search times (``time_s``) and belief-building times (``build_time_s``); JIT
compilation is excluded (warmed on the first seed before the clock matters).

Run: ``python -m benchmarks.bench_replan [--seeds 5] [--repeat 3]``; times are the best of the repeats.
"""

from __future__ import annotations

import argparse

import numpy as np

from planner.replan import Replanner, plan_with_obstacles, remaining_blocked
from planner.scenarios import Scenario, mars


def make_truth(sc: Scenario, hidden: float, seed: int) -> np.ndarray:
    """Blocked mask of the ground truth: the map's blocked cells plus hidden rocks."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 29]))
    orbital = ~sc.costmap.passable
    free = np.flatnonzero(~orbital.ravel())
    free = free[(free != sc.costmap.flat(sc.start)) & (free != sc.costmap.flat(sc.goal))]
    for _ in range(100):
        truth = orbital.copy().ravel()
        truth[rng.choice(free, size=int(round(hidden * orbital.size)), replace=False)] = True
        truth = truth.reshape(orbital.shape)
        if plan_with_obstacles(sc, "astar", truth).found:
            return truth
    raise RuntimeError("no connected ground truth in 100 draws")


def disk(radius: int) -> np.ndarray:
    """Offsets ``(dr, dc)`` within ``radius`` cells (Euclidean)."""
    r = np.arange(-radius, radius + 1)
    dr, dc = np.meshgrid(r, r, indexing="ij")
    ok = dr**2 + dc**2 <= radius**2
    return np.stack([dr[ok], dc[ok]], axis=1)


def drive(sc: Scenario, truth: np.ndarray, radius: int) -> dict:
    """One drive with D* Lite; the scratch astar on every replan; the replan states recorded."""
    belief = ~sc.costmap.passable
    offsets = disk(radius)
    shape = np.array(sc.costmap.shape)

    def reveal(cell: tuple[int, int]) -> None:
        cells = offsets + np.asarray(cell)
        cells = cells[(cells >= 0).all(axis=1) & (cells < shape).all(axis=1)]
        belief[cells[:, 0], cells[:, 1]] = truth[cells[:, 0], cells[:, 1]]

    rp = Replanner(sc, "astar")
    path = rp.initial().cells
    pos, i = sc.start, 0
    states: list[tuple[tuple[int, int], np.ndarray]] = []
    out = {"steps": 0, "d_exp": 0, "a_exp": 0, "d_s": 0.0, "a_s": 0.0, "first_exp": rp.dstar_initial_expansions}
    reveal(pos)
    while pos != sc.goal:
        if remaining_blocked(path[i:], belief):
            states.append((pos, belief.copy()))
            res = rp.replan(pos, belief)
            ref = plan_with_obstacles(sc, "astar", belief, start=pos)
            assert res.found and ref.found and abs(res.metrics.length_m - ref.metrics.length_m) < 1e-9
            out["d_exp"] += res.expansions
            out["a_exp"] += ref.expansions
            out["d_s"] += res.time_s
            out["a_s"] += ref.time_s
            path, i = res.cells, 0
        i += 1
        pos = (int(path[i, 0]), int(path[i, 1]))
        out["steps"] += 1
        reveal(pos)
    out["replans"] = len(states)
    out["states"] = states
    return out


def replay(sc: Scenario, algorithm: str, states: list, cache: bool, repeat: int) -> tuple[float, float, int]:
    """Mean search and build time (s) of ``algorithm`` over the recorded replans (best of
    ``repeat`` replays); paths found."""
    best_search = best_build = float("inf")
    found = 0
    for _ in range(repeat):
        rp = Replanner(sc, algorithm, cache=cache)
        rp.initial()
        search = build = 0.0
        found = 0
        for pos, belief in states:
            res = rp.replan(pos, belief)
            search += res.time_s
            build += res.build_time_s
            found += res.found
        best_search, best_build = min(best_search, search), min(best_build, build)
    n = max(len(states), 1)
    return best_search / n, best_build / n, found


def main() -> None:
    """Run the benchmark and print the table."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--hidden", type=float, default=0.03, help="share of cells with hidden rocks")
    ap.add_argument("--radius", type=int, default=5, help="sensing radius, cells")
    ap.add_argument("--seeds", type=int, default=5, help="drives on seeds 0..N-1")
    ap.add_argument("--repeat", type=int, default=3, help="identical drives per seed; times are the best")
    args = ap.parse_args()
    sc = mars()
    drive(sc, make_truth(sc, args.hidden, 0), args.radius)  # warm-up: every kernel compiled or loaded
    for a in ("astar-norm", "astar-po", "pareto"):
        Replanner(sc, a).initial()
    print(f"mars 100x100, {args.hidden:.0%} hidden rocks, sensing radius {args.radius} cells")
    print("  seed steps replans | expansions D*Lite  astar  ratio | time (ms) D*Lite  astar  ratio")
    tot = {"d_exp": 0, "a_exp": 0, "d_s": 0.0, "a_s": 0.0, "replans": 0}
    all_states: list = []
    for seed in range(args.seeds):
        truth = make_truth(sc, args.hidden, seed)
        runs = [drive(sc, truth, args.radius) for _ in range(args.repeat)]
        r = runs[0]  # the drive and the counts are deterministic; times are the best of the repeats
        r["d_s"] = min(x["d_s"] for x in runs)
        r["a_s"] = min(x["a_s"] for x in runs)
        for k in tot:
            tot[k] += r[k]
        all_states += r["states"]
        print(f"  {seed:4d} {r['steps']:5d} {r['replans']:7d} |            {r['d_exp']:6d} {r['a_exp']:6d} "
              f"{r['a_exp'] / max(r['d_exp'], 1):6.1f} |          {r['d_s'] * 1e3:6.2f} {r['a_s'] * 1e3:6.2f} "
              f"{r['a_s'] / max(r['d_s'], 1e-12):6.1f}")
    print(f"  all {tot['replans']} replans: expansions D*Lite {tot['d_exp']}, astar from scratch {tot['a_exp']}, "
          f"ratio {tot['a_exp'] / max(tot['d_exp'], 1):.1f} (goal >= 5); time {tot['d_s'] * 1e3:.1f} ms vs "
          f"{tot['a_s'] * 1e3:.1f} ms (D* Lite's first full search: {r['first_exp']} expansions)")
    print("  per replan, same replans (ms): algorithm  search  build(cached)  build(rebuilt)  found")
    for a in ("astar-norm", "astar-po", "pareto"):
        s, b, found = replay(sc, a, all_states, True, args.repeat)
        _, b_slow, _ = replay(sc, a, all_states, False, args.repeat)
        print(f"  {a:>41s} {s * 1e3:7.2f} {b * 1e3:14.2f} {b_slow * 1e3:15.2f}  {found}/{len(all_states)}")


if __name__ == "__main__":
    main()
