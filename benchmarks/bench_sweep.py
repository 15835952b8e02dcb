"""Parallel speed-up of ``rover reproduce`` on 2 workers over 1 (issue 12: at least 1.6).

Each run is the command end to end in a fresh process and a fresh output folder (nothing is
resumed), without figures. The two-worker run imports the planner, loads the compiled kernels once
and then forks its two workers (warm, in milliseconds); what it cannot share is serial: the
interpreter and its imports, the kernels' loading, the grid's expansion, the report. So short jobs
are bounded by that fixed cost, longer ones less. Cases:

* ``no-sim``: the full reproduction without MuJoCo (80 environments and Mars at 70 and 250 deg),
  with ``--runs 1`` and with ``--runs R`` seeds (more work per start-up);
* ``sim``: the simulated reproduction on a subset (``--environments 0-79/10``: one environment of
  each of the 8 terrains, no Mars, so the items are of similar size; ``--sim-environments`` for
  another subset: with few items the last one runs alone and bounds the speed-up).

``--figures`` keeps the PNG figures (the command's default; with 2 workers two processes draw them).
Every case runs ``--repeat`` times, 1 and 2 workers alternating, and prints each run's wall time,
its CPU time (user + sys of all its processes), CPU / wall (the parallelism the machine gave), the
load average before it and, on Linux, the CPU that other processes used meanwhile (``other``, from
``/proc/stat``): on a shared machine a ratio means something only when ``other`` is near 0. The
summary line gives the medians and their ratio.

Run: ``python -m benchmarks.bench_sweep [--runs R] [--repeat N] [--skip-sim | --only-sim] [--figures]``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def machine_busy_s() -> float | None:
    """CPU seconds the whole machine has been busy (all cores, ``/proc/stat``), or ``None``."""
    try:
        with open("/proc/stat") as fh:
            ticks = [int(v) for v in fh.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return (sum(ticks) - ticks[3] - ticks[4]) / os.sysconf("SC_CLK_TCK")  # minus idle and iowait


def load_average() -> float | None:
    """The one-minute load average, or ``None``."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return None


def wall(args: list[str], workers: int, figures: bool = False) -> tuple[float, float, float | None]:
    """Wall time, CPU time (all processes) and the other processes' CPU time during ``rover reproduce
    ARGS --workers W`` into a fresh folder (with ``--no-figures`` unless ``figures``).

    CPU / wall is the parallelism the machine actually gave: near 1 on two workers means another
    job held the second core, and the wall-clock ratio then says nothing about the code.
    """
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "sim.cli", "reproduce", *args, *([] if figures else ["--no-figures"]),
               "--workers", str(workers), "--out", str(Path(tmp) / "out")]
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        b0 = machine_busy_s()
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        dt = time.perf_counter() - t0
        b1 = machine_busy_s()
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        other = None if b0 is None or b1 is None else max(0.0, b1 - b0 - cpu)
        return dt, cpu, other


def _line(workers: int, dt: float, cpu: float, other: float | None, load: float | None) -> str:
    return (f"  {workers} worker{'s' if workers > 1 else ' '} {dt:6.2f} s, cpu {cpu:6.2f} s (cpu/wall {cpu / dt:.2f})"
            + ("" if other is None else f", other processes {other:5.2f} s")
            + ("" if load is None else f", load {load:.2f}"))


def main() -> None:
    """Run the cases and print the ratios."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=4, help="seeds of the larger no-sim case (default 4)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each worker count, alternating (default 3)")
    ap.add_argument("--skip-sim", action="store_true", help="leave out the simulated case")
    ap.add_argument("--only-sim", action="store_true", help="only the simulated case")
    ap.add_argument("--sim-environments", default="0-79/10", metavar="LIST",
                    help="paper-sim environments of the simulated case (default 0-79/10)")
    ap.add_argument("--figures", action="store_true",
                    help="draw the PNG figures too, as the command does by default (two processes on 2 workers)")
    args = ap.parse_args()
    cases = [("no-sim, --runs 1 (82 items)", ["--no-sim"]),
             (f"no-sim, --runs {args.runs} ({82 * args.runs} items)", ["--no-sim", "--runs", str(args.runs)])]
    if args.only_sim:
        cases = []
    if not args.skip_sim:
        envs = args.sim_environments
        cases.append((f"sim, --environments {envs} --no-mars", ["--environments", envs, "--no-mars"]))
    wall(["--no-sim", "--environments", "0", "--no-mars"], 1)  # warm the kernel caches
    for name, extra in cases:
        print(f"{name}:", flush=True)
        times: dict[int, list[float]] = {1: [], 2: []}
        for _ in range(max(1, args.repeat)):
            for workers in (1, 2):
                load = load_average()
                dt, cpu, other = wall(extra, workers, args.figures)
                times[workers].append(dt)
                print(_line(workers, dt, cpu, other, load), flush=True)
        t1, t2 = statistics.median(times[1]), statistics.median(times[2])
        print(f"  median: 1 worker {t1:.2f} s, 2 workers {t2:.2f} s, speed-up {t1 / t2:.2f} (goal 1.6)", flush=True)


if __name__ == "__main__":
    main()
