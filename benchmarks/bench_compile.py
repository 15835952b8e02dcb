"""Cold compile time of the planner's kernels: what the first search of each algorithm costs on a
fresh install (an empty numba cache), against ``astar`` compiled the same way in the same run.

Each algorithm runs in its own process with its own empty cache folder (``NUMBA_CACHE_DIR``, which
:mod:`planner.jit_cache` honours), on the 40x40 goal map of :mod:`benchmarks.bench_scale`: the first
search compiles, a second one times the search itself. Printed per algorithm: the first search's
seconds less the second's (the compile time), the three functions whose compilation took longest
(nested: a kernel's time includes the helpers compiled for it), and the ratio to ``astar``'s.

Run: ``python -m benchmarks.bench_compile [-a astar-norm -a astar-po ...]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_WORKER = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
from numba.core import event

spans = {}
class Spans(event.Listener):
    def __init__(self):
        self.t0 = {}
    def on_start(self, ev):
        self.t0[id(ev)] = time.perf_counter()
    def on_end(self, ev):
        name = ev.data["dispatcher"].py_func.__qualname__
        spans[name] = spans.get(name, 0.0) + time.perf_counter() - self.t0.pop(id(ev), time.perf_counter())

event.register("numba:compile", Spans())
from benchmarks.bench_scale import goal_map
from planner.plan import plan, prepare

problem = prepare(goal_map(40), corner_cutting=False)
t0 = time.perf_counter()
plan(problem, sys.argv[2])
first = time.perf_counter() - t0
t0 = time.perf_counter()
plan(problem, sys.argv[2])
again = time.perf_counter() - t0
print(json.dumps({"compile_s": first - again, "search_s": again, "spans": spans}))
"""


def cold_compile(algorithm: str) -> dict:
    """Compile seconds of ``algorithm``'s first search in a fresh process with an empty cache."""
    with tempfile.TemporaryDirectory(prefix="rover-bench-compile-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-c", _WORKER, str(ROOT), algorithm], env=env, check=True,
                             capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    """Compile each algorithm cold and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-a", "--algorithm", action="append", dest="algorithms",
                    help="algorithm to compile (repeatable; default astar-norm, astar-po, pareto)")
    args = ap.parse_args()
    algorithms = args.algorithms or ["astar-norm", "astar-po", "pareto"]
    peer = cold_compile("astar")
    print(f"cold compile on the 40x40 goal map (an empty numba cache per process); peer: astar "
          f"{peer['compile_s']:.1f} s")
    print(f"{'algorithm':<16} {'compile s':>10} {'/ astar':>8}  longest compilations (nested)")
    for name in algorithms:
        r = cold_compile(name)
        top = sorted(r["spans"].items(), key=lambda kv: -kv[1])[:3]
        spans = ", ".join(f"{k} {v:.1f} s" for k, v in top)
        print(f"{name:<16} {r['compile_s']:>10.1f} {r['compile_s'] / peer['compile_s']:>8.1f}  {spans}")


if __name__ == "__main__":
    main()
