"""The first searches of a fresh process: what the JIT costs, and that ``time_s`` leaves it out.

A child process imports the planner, prepares ``mars`` and plans it once with ``astar``,
``astar-norm``, ``astar-po`` and ``pareto``, and prints, per algorithm, the wall time of the
``plan()`` call (warm-up, cache loading or compilation included) and the search's own ``time_s``.
With a warm numba cache the call is mostly the cache's loading; with ``--cold``
the project's numba caches (``planner/``, ``sim/`` ``__pycache__/*.nbi``, ``*.nbc``) are deleted
first, so the child compiles every kernel (minutes). In both cases ``time_s`` should be the search
alone, a few milliseconds on ``mars``: a kernel compiled for other argument types than the
warm-up's would show here as seconds of ``time_s`` (as it did before the kernels took read-only
inputs, :mod:`planner.readonly`).

Run: ``python -m benchmarks.bench_first_plan [--cold] [--repeat N]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ALGORITHMS = ("astar", "astar-norm", "astar-po", "pareto")

_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
from planner.plan import plan, prepare
from planner.scenarios import load_scenario
p = prepare(load_scenario("mars"))
out = {"imports_s": time.perf_counter() - t0}
for a in sys.argv[1:]:
    s = time.perf_counter()
    r = plan(p, a)
    out[a] = (time.perf_counter() - s, r.time_s)
print(json.dumps(out))
"""


def clear_caches(root: Path) -> int:
    """Delete the numba cache files under ``root``'s ``planner`` and ``sim``; returns how many."""
    files = [f for pkg in ("planner", "sim") for pat in ("*.nbi", "*.nbc") for f in (root / pkg).rglob(pat)]
    for f in files:
        f.unlink()
    return len(files)


def main() -> None:
    """Run the child ``--repeat`` times and print its numbers."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cold", action="store_true", help="delete the project's numba caches before the first run")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    root = Path(__file__).resolve().parent.parent
    if args.cold:
        print(f"deleted {clear_caches(root)} numba cache files")
    for k in range(args.repeat):
        res = json.loads(subprocess.run([sys.executable, "-c", _CHILD, *ALGORITHMS], capture_output=True, text=True,
                                        check=True, cwd=root).stdout)
        label = "cold" if args.cold and k == 0 else "warm"
        parts = [f"{a} call {res[a][0]:.3f} s, time_s {res[a][1] * 1e3:.1f} ms" for a in ALGORITHMS]
        print(f"run {k + 1} ({label} cache): imports and mars {res['imports_s']:.2f} s; " + "; ".join(parts))


if __name__ == "__main__":
    main()
