"""Would indexing ``astar-norm``'s open list pay? How much of it a bounding-box bound rules out.

Runs ``astar-norm`` (the planner's flat kernel) on the 1000x1000 goal map of
``benchmarks/bench_scale.py`` and, at a few points of the search, groups the open list into blocks
of B members (ordered by entry, by cell, by ``g`` or by ``g + h``) and counts the blocks whose
lower bound of the normalised sum (the weighted sum of the block's per-criterion minima) does not
exceed the smallest score: those a branch and bound would still have to scan. Printed: the share
of members scanned. Near 100 %, an index over the open list cannot beat the vector scan.

Run: ``python -m benchmarks.pool_bounds [--at 300000 3000000 6000000]``.
"""

from __future__ import annotations

import argparse

import numpy as np

from benchmarks.bench_scale import goal_map
from planner.astar_po import MODE_NORM, FlatSearch, kernel_inputs
from planner.plan import prepare


def scanned_share(x: np.ndarray, order: np.ndarray, block: int) -> float:
    """Share of members in blocks (of ``block`` consecutive members in ``order``) whose bound does
    not rule them out against the smallest normalised sum."""
    lo, hi = x.min(axis=1), x.max(axis=1)
    span = hi - lo
    w = np.divide(1.0, span, out=np.zeros_like(span), where=span > 0)
    best = (((x - lo[:, None]) * w[:, None]).sum(axis=0)).min()
    xs = x[:, order]
    nb = -(-xs.shape[1] // block)
    padded = np.concatenate([xs, np.full((x.shape[0], nb * block - xs.shape[1]), np.inf)], axis=1)
    bound = ((padded.reshape(x.shape[0], nb, block).min(axis=2) - lo[:, None]) * w[:, None]).sum(axis=0)
    return min(1.0, float((bound <= best + 1e-8).sum() * block) / xs.shape[1])


def main() -> None:
    """Run the search to each point and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--at", type=int, nargs="+", default=[300_000, 3_000_000, 6_000_000])
    args = ap.parse_args()
    problem = prepare(goal_map(1000), corner_cutting=False)
    run = FlatSearch(*kernel_inputs(problem), MODE_NORM)
    print(f"{'expansions':>11} {'open':>6} {'order':>6} {'B':>4} {'scanned':>8}")
    for target in sorted(args.at):
        run.advance(target - run.expansions)
        count = int(run.ints[3])
        x = run.x[:, :count]
        orders = {"entry": np.argsort(run.pord[:count]), "cell": np.argsort(run.pid[:count]),
                  "g": np.argsort(x[0]), "g+h": np.argsort(x[0] + x[1])}
        for name, order in orders.items():
            for block in (32, 128):
                print(f"{run.expansions:>11} {count:>6} {name:>6} {block:>4} {scanned_share(x, order, block):>8.1%}")


if __name__ == "__main__":
    main()
