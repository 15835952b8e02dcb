"""The tiles over ``astar-po``'s front (:mod:`planner.po_flat_tiles`) against the pass over the whole
front they replace, on the goal map.

``astar-po`` on the 1000x1000 goal map of ``benchmarks/bench_scale.py``, the planner's flat kernel
with the tiles as the planner uses them (fronts of 256 cells or more) and no score index, the same
with the score index over the front from 1,024 members (as ``astar-norm`` uses it over the open
list), and the peer: the planner's kernel with one vector pass over the front per dominance query
(tiles never queried). Each runs in its own process, in rotating rounds; printed: the best
nanoseconds per expansion over the expansions 0-1 M, 1-6 M, 6-10 M and 10-15 M, and each against
the pass's.

``--study`` prints instead what the tiles rely on: at a few points of the search, for tiles of
8-64 cells on a side, how many tiles and members a query has to visit (vectors: 200 front cells
and 200 off-front open cells), against the front's size; and the same for buckets of the front
sorted by ``g``.

Run: ``python -m benchmarks.bench_front_tiles [--rounds N] [--study]``.
"""

from __future__ import annotations

import numpy as np

from benchmarks.bench_scale import goal_search
from benchmarks.common import configs_main, segment_times
from planner.astar_po import FlatSearch

#: Options of :class:`planner.po_flat.FlatSearch`; the last is the peer.
CONFIGS = {"tiles (the planner's)": {}, "score index on the front": {"min_count": 1024},
           "pass over the front": {"tiles_from": 10**12}}
SEGMENTS = (1_000_000, 6_000_000, 10_000_000, 15_000_000)


def _search(**opts: int) -> FlatSearch:
    return goal_search("astar-po", **opts)


def one(name: str) -> list[float]:
    """Seconds per expansion of one configuration over each segment (a fresh search)."""
    _search(**CONFIGS[name]).advance(1000)  # compiled (or loaded) outside the clock
    return segment_times(_search(**CONFIGS[name]).advance, SEGMENTS)


def _visits(lo: np.ndarray, hi: np.ndarray, size: np.ndarray, q: np.ndarray) -> tuple[float, float, float, float]:
    """Mean boxes and members a query visits: for a dominator (lower corner <= q) and for the
    members q dominates (upper corner >= q)."""
    up = (lo[None] <= q[:, None]).all(-1)
    down = (hi[None] >= q[:, None]).all(-1)
    return up.sum(1).mean(), (up * size).sum(1).mean(), down.sum(1).mean(), (down * size).sum(1).mean()


def study() -> None:
    """Boxes and members visited per query, by tile side, at 1, 3 and 6 M expansions."""
    run = _search(tiles_from=10**12)
    width = 1000
    rng = np.random.default_rng(0)
    for target in SEGMENTS:
        run.advance(target - run.expansions)
        count = int(run.ints[3])
        x, cells = run.x[:3, :count].T, run.pid[:count]
        open_cells = np.flatnonzero(run.state == 1)
        q = np.vstack([x[rng.choice(count, 200)], run.cn[rng.choice(open_cells, 200), :3]])
        print(f"{run.expansions:,} expansions: front {count}, open {len(open_cells)}")
        for side in (8, 16, 32, 64):
            tile = (cells // width) // side * ((width + side - 1) // side) + (cells % width) // side
            _, inv = np.unique(tile, return_inverse=True)
            lo = np.full((inv.max() + 1, 3), np.inf)
            hi = np.full((inv.max() + 1, 3), -np.inf)
            np.minimum.at(lo, inv, x)
            np.maximum.at(hi, inv, x)
            tu, mu, td, md = _visits(lo, hi, np.bincount(inv), q)
            print(f"  tiles {side:>2}x{side:<2}: {inv.max() + 1:>4} tiles; a dominator: {tu:4.1f} tiles, {mu:5.0f} "
                  f"members; dominated: {td:4.1f} tiles, {md:5.0f} members")
        order = np.argsort(x[:, 0], kind="stable")
        for size in (16, 32):
            groups = [order[i : i + size] for i in range(0, count, size)]
            lo = np.array([x[g].min(0) for g in groups])
            hi = np.array([x[g].max(0) for g in groups])
            tu, mu, td, md = _visits(lo, hi, np.array([len(g) for g in groups]), q)
            print(f"  g-sorted buckets of {size}: a dominator: {mu:5.0f} members; dominated: {md:5.0f} members")


def main() -> None:
    """Run the configurations in rotating rounds and print the table (or the study)."""
    configs_main(__doc__, "benchmarks.bench_front_tiles", CONFIGS, one, "pass over the front",
                 ("0-1 M ns (/ pass)", "1-6 M", "6-10 M", "10-15 M"),
                 ("--study", "boxes and members a query visits, by tile side", study))


if __name__ == "__main__":
    main()
