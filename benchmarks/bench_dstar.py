"""``DStarLite`` repairs against ``astar`` replanning from scratch, over the same replans.

A 200x200 grid of 1 m cells (``--terrain random``: 20 % known rocks; ``--terrain mars``: the
Mars-like terrain's slope mask plus 20 % known rocks) hides rocks on a further 5 % of the cells.
The rover sees the true map within a 5-cell radius of its cell: it looks before it plans, then
walks its path one cell per step and looks again. When a newly seen rock blocks the rest of its
path (a cell of it, or a side cell of one of its diagonals: corner rule on) it replans from its
current cell on its belief with both planners: D* Lite moves its start, takes the cells revealed
since its last replan and repairs; ``astar`` (:class:`planner.astar.AStarWorkspace`, its move mask
updated around the changed cells)
searches the same belief from scratch. Their lengths must agree; the rover follows D* Lite's path.
Times are wall times of those calls (JIT compilation excluded), D* Lite's including its updates,
best of ``--repeat`` identical walks.

Run: ``python -m benchmarks.bench_dstar``. Goal: at least 5x fewer expansions over the replans.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from planner.astar import AStarWorkspace
from planner.costmap import Costmap
from planner.dstar_lite import DStarLite
from planner.grid import move_mask, step_lengths_m
from planner.rover import MARS_GRAVITY_MPS2, RoverParams
from planner.scenarios import mars_terrain
from planner.terrain import random_obstacles


def make_world(size: int, terrain: str, known: float, hidden: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``(belief, truth)`` passable masks: truth = belief minus the hidden rocks (start and goal
    stay connected in the truth, hence in the belief)."""
    shape = (size, size)
    rng = np.random.default_rng(seed)
    base = np.ones(shape, dtype=bool)
    if terrain == "mars":
        limit = RoverParams.default(MARS_GRAVITY_MPS2).max_slope_deg
        base = Costmap(1.0, np.zeros(shape, dtype=bool), mars_terrain(shape), max_slope_deg=limit).passable
    rocks = random_obstacles(shape, known + hidden, rng, (0, 0), (size - 1, size - 1), passable=base)
    where = np.flatnonzero(rocks)
    hidden_rocks = rng.choice(where, size=int(round(hidden * size * size)), replace=False)
    truth = base & ~rocks
    belief = truth.copy().ravel()
    belief[hidden_rocks] = True
    return belief.reshape(shape), truth


def disk(radius: int) -> np.ndarray:
    """Offsets ``(dr, dc)`` within ``radius`` cells (Euclidean)."""
    r = np.arange(-radius, radius + 1)
    dr, dc = np.meshgrid(r, r, indexing="ij")
    ok = dr**2 + dc**2 <= radius**2
    return np.stack([dr[ok], dc[ok]], axis=1)


def path_blocked(path: np.ndarray, belief: np.ndarray) -> bool:
    """Whether a cell of ``path`` or a side cell of one of its diagonals is believed blocked."""
    if not belief[path[:, 0], path[:, 1]].all():
        return True
    a, b = path[:-1], path[1:]
    diag = (a[:, 0] != b[:, 0]) & (a[:, 1] != b[:, 1])
    a, b = a[diag], b[diag]
    return not (belief[b[:, 0], a[:, 1]].all() and belief[a[:, 0], b[:, 1]].all())


def length_of(flat: np.ndarray, width: int) -> float:
    """Length in cells of a flat path."""
    d = np.abs(np.diff(np.stack([flat // width, flat % width], axis=1), axis=0))
    return float(np.hypot(d[:, 0], d[:, 1]).sum())


def run(size: int, terrain: str, known: float, hidden: float, radius: int, seed: int) -> dict[str, float]:
    """Walk one rover to the goal; return totals for both planners."""
    belief, truth = make_world(size, terrain, known, hidden, seed)
    n = size
    goal = (n - 1, n - 1)
    offsets = disk(radius)
    step = step_lengths_m(1.0)

    def reveal(cell: tuple[int, int]) -> np.ndarray:
        cells = offsets + np.asarray(cell)
        inside = (cells >= 0).all(axis=1) & (cells < n).all(axis=1)
        cells = cells[inside]
        new = cells[belief[cells[:, 0], cells[:, 1]] & ~truth[cells[:, 0], cells[:, 1]]]
        belief[new[:, 0], new[:, 1]] = False
        return new

    mask = move_mask(belief)  # belief: passable as far as the rover knows
    ws = AStarWorkspace(mask, n)  # holds ``mask`` itself: refresh_mask updates what A* sees

    def refresh_mask(cells: np.ndarray) -> None:
        """The move bits of the cells within one cell of ``cells`` (the map change), recomputed on a
        window one cell larger (so every neighbour and side cell is in it)."""
        lo = np.maximum(cells.min(axis=0) - 1, 0)
        hi = np.minimum(cells.max(axis=0) + 1, n - 1)
        wlo, whi = np.maximum(lo - 1, 0), np.minimum(hi + 1, n - 1)
        sub = move_mask(belief[wlo[0]:whi[0] + 1, wlo[1]:whi[1] + 1]).reshape(whi - wlo + 1)
        mask.reshape(n, n)[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1] = sub[lo[0] - wlo[0]:hi[0] - wlo[0] + 1,
                                                                   lo[1] - wlo[1]:hi[1] - wlo[1] + 1]

    def astar(cell: tuple[int, int]) -> tuple[np.ndarray, int]:
        path, expansions, _ = ws.run(cell[0] * n + cell[1], goal[0] * n + goal[1], step, 1.0)
        return path, expansions

    # warm-up: compile (or load) every kernel on a throw-away copy
    warm = DStarLite(belief.copy(), 1.0, goal, (0, 0))
    warm.compute()
    warm.move_start((0, 1))
    warm.update_cells(np.array([[1, 1]]), False)
    warm.compute()
    astar((0, 0))

    pos = (0, 0)
    seen = reveal(pos)
    if len(seen):
        refresh_mask(seen)
    t0 = time.perf_counter()
    d = DStarLite(belief, 1.0, goal, pos)
    res = d.compute()
    first_d = (time.perf_counter() - t0, res.expansions)
    t0 = time.perf_counter()
    apath, aexp = astar(pos)
    first_a = (time.perf_counter() - t0, aexp)
    assert abs(length_of(apath, n) - res.length_m) < 1e-6
    path, i = res.cells, 0
    pending: list[np.ndarray] = []
    replans = steps = 0
    d_time = a_time = 0.0
    d_exp = a_exp = 0
    while pos != goal:
        i += 1
        pos = (int(path[i, 0]), int(path[i, 1]))
        steps += 1
        new = reveal(pos)
        if len(new):
            pending.append(new)
        if len(new) and path_blocked(path[i:], belief):
            replans += 1
            t0 = time.perf_counter()
            changed = np.concatenate(pending)
            d.move_start(pos)
            d.update_cells(changed, False)
            res = d.compute()
            d_time += time.perf_counter() - t0
            d_exp += res.expansions
            pending = []
            t0 = time.perf_counter()
            refresh_mask(changed)  # A*'s map update, as update_cells is D* Lite's
            apath, aexp = astar(pos)
            a_time += time.perf_counter() - t0
            a_exp += aexp
            assert res.found and abs(length_of(apath, n) - res.length_m) < 1e-6
            path, i = res.cells, 0
    return {
        "replans": replans, "steps": steps,
        "d_first_exp": first_d[1], "a_first_exp": first_a[1], "d_first_s": first_d[0], "a_first_s": first_a[0],
        "d_exp": d_exp, "a_exp": a_exp, "d_s": d_time, "a_s": a_time,
    }


def main() -> None:
    """Run the benchmark and print expansions, times and ratios."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=200)
    ap.add_argument("--terrain", choices=("random", "mars"), default="random")
    ap.add_argument("--known", type=float, default=0.2, help="fraction of cells with known rocks")
    ap.add_argument("--hidden", type=float, default=0.05, help="fraction of cells with hidden rocks")
    ap.add_argument("--radius", type=int, default=5, help="sensing radius, cells")
    ap.add_argument("--seeds", type=int, default=5, help="rover runs on seeds 0..N-1")
    ap.add_argument("--repeat", type=int, default=3, help="walks per seed; times are the best of them")
    args = ap.parse_args()
    print(f"{args.size}x{args.size} {args.terrain}, {args.known:.0%} known + {args.hidden:.0%} hidden rocks, "
          f"sensing radius {args.radius} cells, start (0,0) goal ({args.size - 1},{args.size - 1})")
    print("                      first plan: expansions |   replans: expansions   |  replans: time (ms)")
    print("  seed  steps replans     D*Lite    astar      |  D*Lite   astar   ratio |  D*Lite  astar  ratio")
    tot = {"d_exp": 0, "a_exp": 0, "d_s": 0.0, "a_s": 0.0}
    for seed in range(args.seeds):
        runs = [run(args.size, args.terrain, args.known, args.hidden, args.radius, seed) for _ in range(args.repeat)]
        r = runs[0]  # the walk and the counts are deterministic; times are the best of the repeats
        for k in ("d_s", "a_s", "d_first_s", "a_first_s"):
            r[k] = min(x[k] for x in runs)
        for k in tot:
            tot[k] += r[k]
        print(f"  {seed:4d} {r['steps']:6d} {r['replans']:7d} {r['d_first_exp']:10d} {r['a_first_exp']:8d}      | "
              f"{r['d_exp']:7d} {r['a_exp']:7d} {r['a_exp'] / max(r['d_exp'], 1):7.1f} | "
              f"{r['d_s'] * 1e3:7.1f} {r['a_s'] * 1e3:6.1f} {r['a_s'] / max(r['d_s'], 1e-12):6.1f}")
    print(f"  all replans: expansions D*Lite {tot['d_exp']}, astar {tot['a_exp']}, "
          f"ratio astar / D*Lite = {tot['a_exp'] / max(tot['d_exp'], 1):.1f} (goal >= 5)")
    print(f"  all replans: time D*Lite {tot['d_s'] * 1e3:.1f} ms, astar {tot['a_s'] * 1e3:.1f} ms, "
          f"ratio astar / D*Lite = {tot['a_s'] / max(tot['d_s'], 1e-12):.1f}")


if __name__ == "__main__":
    main()
