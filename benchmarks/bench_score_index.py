"""The score index (:mod:`planner.po_flat_index`) against the vector scan it replaces, on the goal map.

``astar-norm`` on the 1000x1000 goal map of ``benchmarks/bench_scale.py``, the planner's flat
kernel with the index as the planner builds it, with other thresholds, without its prefetch of
the selected cell's neighbourhood (:func:`planner.po_flat.flat_slice`), and with no index (the
peer: the same kernel scanning its whole open list at every selection). Each configuration runs
in its own process, in rounds that each start at another configuration (two searches stepped in
turn in one process penalise the one with the larger working set); printed: the best nanoseconds
per expansion over the expansions 0-100 k, 100 k-1 M, 1-2 M and 2-6 M, and each against the scan's.

``--ranges`` prints instead what the index relies on: how often each end of the open list's
criterion ranges moves, at a few points of the search; then, over the whole search with the
planner's index, how many selections the queue of next choices answers (a few minutes).

Run: ``python -m benchmarks.bench_score_index [--rounds N] [--ranges]``.
"""

from __future__ import annotations

import numpy as np

from benchmarks.bench_scale import goal_search
from benchmarks.common import configs_main, segment_times
from planner.po_flat_queue import QCAP, QFILLS, QHITS, QMOVED, QWIN

#: Configurations of :class:`planner.po_flat.FlatSearch`'s index; the last is the peer.
CONFIGS = {
    "planner (from 1,024 members, drift 2e-4)": {},
    "from 384 members": {"min_count": 384},
    "drift 2e-3": {"drift": 2e-3},
    "drift 5e-5": {"drift": 5e-5},
    "no prefetch": {"prefetch": False},
    "scan (no index)": {"min_count": 10**12},
}
SEGMENTS = (100_000, 1_000_000, 2_000_000, 6_000_000)


def one(name: str) -> list[float]:
    """Seconds per expansion of one configuration over each segment (a fresh search)."""
    goal_search("astar-norm", **CONFIGS[name]).advance(1000)  # compiled (or loaded) outside the clock
    return segment_times(goal_search("astar-norm", **CONFIGS[name]).advance, SEGMENTS)


def ranges() -> None:
    """Per criterion, the share of expansions at which the open list's minimum or maximum moves."""
    run = goal_search("astar-norm", min_count=10**12)
    names = ("g", "h", "e", "s")
    print(f"{'expansions':>11} {'open':>6}  " + "  ".join(f"{end} {c:>2}" for end in ("min", "max") for c in names))
    for target in (300_000, 1_000_000, 3_000_000):
        run.advance(target - run.expansions)
        moved, prev = np.zeros(8), None
        for _ in range(2000):
            run.advance(1)
            xs = run.x[:, : int(run.ints[3])]
            now = np.concatenate([xs.min(axis=1), xs.max(axis=1)])
            if prev is not None:
                moved += now != prev
            prev = now
        print(f"{run.expansions:>11} {int(run.ints[3]):>6}  " + "  ".join(f"{m / 1999:6.1%}" for m in moved))
    queue()


def queue() -> None:
    """With the planner's index, over 2 M expansions ending at a few points of the whole search: the
    share of selections the queue of next choices answered, the fills (the index's branch and
    bound) and the range moves it followed (:mod:`planner.po_flat_queue`)."""
    run = goal_search("astar-norm")
    qi = run.ix[9]
    print(f"\nqueue of next choices (window {run.ix[7][QWIN]:g}, {QCAP} entries), per selection over 2 M expansions:")
    print(f"{'expansions':>11} {'open':>6}  answered  fills  ranges moved")
    for stop in (10_000_000, 40_000_000, 80_000_000, 120_000_000, 160_000_000, 195_000_000):
        run.advance(stop - 2_000_000 - run.expansions)
        before = qi[[QHITS, QFILLS, QMOVED]].copy()
        done = run.expansions
        run.advance(2_000_000)
        d = (qi[[QHITS, QFILLS, QMOVED]] - before) / max(run.expansions - done, 1)
        print(f"{run.expansions:>11} {int(run.ints[3]):>6}  {d[0]:8.1%}  {d[1]:5.1%}  {d[2]:12.1%}")


def main() -> None:
    """Run the configurations in rotating rounds and print the table (or the range moves)."""
    configs_main(__doc__, "benchmarks.bench_score_index", CONFIGS, one, "scan (no index)",
                 ("0-100 k ns (/ scan)", "100 k-1 M", "1-2 M", "2-6 M"),
                 ("--ranges", "how often the ranges' ends move", ranges))


if __name__ == "__main__":
    main()
