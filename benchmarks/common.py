"""Timing helpers shared by the benchmarks: best-of-N wall time of a call, and configurations run
in separate processes in rotating rounds."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any


def best_of(fn: Callable[[], Any], repeat: int = 5) -> tuple[float, Any]:
    """Smallest wall time over ``repeat`` calls, and the last call's result."""
    best, out = best_of_alternating({"": fn}, repeat)
    return best[""], out.get("")


def best_of_alternating(fns: dict[str, Callable[[], Any]], repeat: int = 5) -> tuple[dict[str, float], dict[str, Any]]:
    """Smallest wall time of each function over ``repeat`` rounds that call them in turn (so all see
    the same stretches of a shared machine), and each one's last result."""
    best = dict.fromkeys(fns, float("inf"))
    out: dict[str, Any] = {}
    for _ in range(repeat):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            out[k] = fn()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best, out


def paired_ratios(fa: Callable[[], float], fb: Callable[[], float], pairs: int = 100) -> list[float]:
    """``fb() / fa()`` over ``pairs`` back-to-back pairs, the order swapped every other pair (each
    function returns its own time). A pair sees one stretch of a shared machine, so the median of
    the ratios moves far less between runs than a ratio of best times does."""
    out = []
    for i in range(pairs):
        if i % 2:
            a = fa()
            b = fb()
        else:
            b = fb()
            a = fa()
        out.append(b / a)
    return out


def rounds_in_processes(module: str, names: list[str], rounds: int) -> dict[str, list[float]]:
    """Best values of each configuration ``name``, each run alone in a fresh process
    (``python -m module --one name`` printing a JSON list), in ``rounds`` rounds that each start at
    another configuration: two searches stepped in turn in one process penalise the one with the
    larger working set, and the machine's load drifts."""
    best: dict[str, list[float]] = {}
    for r in range(rounds):
        for name in names[r % len(names):] + names[: r % len(names)]:
            res = subprocess.run([sys.executable, "-m", module, "--one", name], capture_output=True, text=True,
                                 check=True)
            vals = json.loads(res.stdout)
            best[name] = [min(a, b) for a, b in zip(best.get(name, [float("inf")] * len(vals)), vals, strict=True)]
    return best


def segment_times(advance: Callable[[int], Any], segments: tuple[int, ...]) -> list[float]:
    """Seconds per expansion of a fresh search (``advance(k)``: ``k`` more expansions) over the
    expansions ``0-segments[0]``, ``segments[0]-segments[1]``, ..."""
    out, done = [], 0
    for end in segments:
        t0 = time.perf_counter()
        advance(end - done)
        out.append((time.perf_counter() - t0) / (end - done))
        done = end
    return out


def print_against_peer(best: dict[str, list[float]], peer: str, headers: tuple[str, ...]) -> None:
    """One row per configuration: nanoseconds per expansion per segment, and each over ``peer``'s."""
    width = max(len(name) for name in best)
    print(f"{'configuration':>{width}}  " + "  ".join(f"{h:>22}" for h in headers))
    for name, vals in best.items():
        print(f"{name:>{width}}  " + "  ".join(f"{v * 1e9:>13.0f} ({v / p:4.2f}x)"
                                               for v, p in zip(vals, best[peer], strict=True)))


def configs_main(doc: str, module: str, configs: dict[str, dict], one: Callable[[str], list[float]],
                 peer: str, headers: tuple[str, ...], extra: tuple[str, str, Callable[[], None]]) -> None:
    """Command line of a benchmark of kernel configurations: ``--rounds N`` runs each configuration
    in its own process (:func:`rounds_in_processes`, the child is called with ``--one NAME``) and
    prints them against ``peer``; the flag ``extra = (name, help, fn)`` runs ``fn`` instead."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument(extra[0], action="store_true", help=extra[1])
    ap.add_argument("--one", choices=configs, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(one(args.one)))
    elif getattr(args, extra[0].lstrip("-")):
        extra[2]()
    else:
        print_against_peer(rounds_in_processes(module, list(configs), args.rounds), peer, headers)
