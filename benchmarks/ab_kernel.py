"""Two versions of the paper's flat kernel in lockstep: the same search on the goal map, in turns.

On this shared machine the speed of a long search drifts by 10-40 % over minutes, so two versions
timed one after the other differ by more than most changes do. Here two worker processes, each
importing the planner from its own source tree (``--a``, ``--b``: a checkout of this repository,
e.g. a ``git worktree`` of the commit to compare with) and each with its own score-index options
(``--a-options``, ``--b-options``: JSON keyword arguments of :class:`planner.po_flat.FlatSearch`),
run the same search of ``astar-norm`` or ``astar-po`` on the 1000x1000 goal map of
:mod:`benchmarks.bench_scale`. Both first advance to ``--start`` expansions untimed, then take turns
of ``--turn`` expansions until ``--stop``: one process runs while the other waits, so both see
the same stretches of the machine's time. Printed: each version's nanoseconds per expansion, the
ratio B / A over the whole stretch and the median of the turns' ratios, and whether the two
searches reached the same state (a hash of the costs, entry orders and states of the cells they
touched: the paper's rule makes the same choices in every version, so a difference is a bug).

Run: ``python -m benchmarks.ab_kernel --a /tmp/base --b . [--rule astar-po] [--start N] [--stop N]
[--turn N] [--a-options '{"min_count": 512}'] [--map mars1000]`` (``--map marsN``: the mars-like
map of ``N`` x ``N`` cells of :mod:`benchmarks.bench_scale` instead of the goal map).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

_WORKER = r"""
import hashlib, json, sys, time
sys.path.insert(0, sys.argv[1])
if sys.argv[4] == "goal":
    from benchmarks.bench_scale import goal_search
else:  # a mars-like map, built here: older trees' benchmarks may not know it
    from planner.astar_po import MODE_NORM, MODE_PO, FlatSearch, kernel_inputs
    from planner.plan import prepare
    from planner.scenarios import mars
    side = int(sys.argv[4][4:])
    inputs = kernel_inputs(prepare(mars(shape=(side, side))))
    def goal_search(rule, **options):
        return FlatSearch(*inputs, MODE_PO if rule == "astar-po" else MODE_NORM, **options)
goal_search(sys.argv[2]).advance(1000)  # compiled (or loaded) before the clock
run = goal_search(sys.argv[2], **json.loads(sys.argv[3]))
print("ready", flush=True)
for line in sys.stdin:
    if line.strip() == "hash":
        touched = run.state > 0
        h = hashlib.sha1(run.g[touched].tobytes() + run.order_of[touched].tobytes()
                         + run.state.astype("int8").tobytes()).hexdigest()[:12]
        print(h, run.expansions, flush=True)
        continue
    t0 = time.perf_counter()
    run.advance(int(line))
    print(time.perf_counter() - t0, flush=True)
"""


class Worker:
    """One version's search in a child process, advanced on request."""

    def __init__(self, root: Path, rule: str, options: str, grid: str = "goal") -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", _WORKER, str(root.resolve()), rule, options, grid],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        if self._ask(None) != "ready":
            raise SystemExit(f"ab_kernel: the worker for {root} did not start")

    def _ask(self, line: str | None) -> str:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        if line is not None:
            self.proc.stdin.write(line + "\n")
            self.proc.stdin.flush()
        return self.proc.stdout.readline().strip()

    def advance(self, n: int) -> float:
        """Seconds that ``n`` more expansions took."""
        return float(self._ask(str(n)))

    def state(self) -> str:
        """Hash of the search's state and its expansions so far."""
        return self._ask("hash")

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait()


def main() -> None:
    """Run both versions in turns and print the ratio."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--a", type=Path, default=Path("."), help="source tree of version A (default: here)")
    ap.add_argument("--b", type=Path, default=Path("."), help="source tree of version B (default: here)")
    ap.add_argument("--a-options", default="{}", help="FlatSearch options of A, as JSON")
    ap.add_argument("--b-options", default="{}", help="FlatSearch options of B, as JSON")
    ap.add_argument("--rule", choices=["astar-norm", "astar-po"], default="astar-norm")
    ap.add_argument("--start", type=int, default=0, help="expansions run untimed first")
    ap.add_argument("--stop", type=int, default=2_000_000)
    ap.add_argument("--turn", type=int, default=100_000, help="expansions per turn")
    ap.add_argument("--map", default="goal",
                    help="goal (the 1000x1000 goal map) or marsN: the mars-like map of N x N cells of "
                         "benchmarks/bench_scale.py (its search ends sooner: keep --stop below its expansions)")
    args = ap.parse_args()
    for o in (args.a_options, args.b_options):
        json.loads(o)
    if args.map != "goal" and not (args.map.startswith("mars") and args.map[4:].isdigit()):
        raise SystemExit(f"ab_kernel: --map must be goal or marsN, got {args.map!r}")
    workers = [Worker(args.a, args.rule, args.a_options, args.map),
               Worker(args.b, args.rule, args.b_options, args.map)]
    try:
        if args.start:
            for w in workers:
                w.advance(args.start)
        total = [0.0, 0.0]
        ratios = []
        done = args.start
        while done < args.stop:
            n = min(args.turn, args.stop - done)
            dt = [w.advance(n) for w in workers]
            total[0] += dt[0]
            total[1] += dt[1]
            ratios.append(dt[1] / dt[0])
            done += n
        span = max(done - args.start, 1)
        states = [w.state() for w in workers]
    finally:
        for w in workers:
            w.close()
    where = "goal map" if args.map == "goal" else args.map
    print(f"{args.rule}, {where}, expansions {args.start:,}-{done:,} in turns of {args.turn:,}")
    print(f"  A {args.a} {args.a_options}: {total[0] / span * 1e9:.0f} ns/expansion")
    print(f"  B {args.b} {args.b_options}: {total[1] / span * 1e9:.0f} ns/expansion")
    print(f"  B / A = {total[1] / total[0]:.3f} (median of {len(ratios)} turns {statistics.median(ratios):.3f})")
    same = states[0] == states[1]
    print(f"  same search state: {'yes' if same else 'NO'} ({states[0]} / {states[1]})")
    if not same:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
