"""Arguments shared by the sub-commands (scenario, seed, sun, endpoints) and their parsing."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from planner.plan import PlanResult
from planner.scenarios import Scenario, load_scenario


def parse_cell(text: str) -> tuple[int, int]:
    """Parse ``ROW,COL`` into a cell (argparse type)."""
    try:
        r, c = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected ROW,COL (two integers), got {text!r}") from None
    return (r, c)


def add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    """``[SCENARIO] --seed --sun-azimuth --sun-elevation --start --goal --corner-cutting``."""
    parser.add_argument("scenario", nargs="?", default="mars",
                        help="mars (default), paper-sim:K (K=0..79), or a .npz / .toml file")
    parser.add_argument("--seed", type=int, default=None, help="obstacle-layout seed (default 0)")
    parser.add_argument("--sun-azimuth", type=float, default=None, metavar="DEG",
                        help="sun azimuth, degrees clockwise from north (mars default 70)")
    parser.add_argument("--sun-elevation", type=float, default=None, metavar="DEG",
                        help="sun elevation above the horizon, degrees (default 30)")
    parser.add_argument("--start", type=parse_cell, default=None, metavar="ROW,COL")
    parser.add_argument("--goal", type=parse_cell, default=None, metavar="ROW,COL")
    parser.add_argument("--corner-cutting", action="store_true",
                        help="allow diagonal moves past a blocked side cell")


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Build the scenario the shared arguments describe (raises ``InputError``)."""
    return load_scenario(args.scenario, seed=args.seed, sun_azimuth_deg=args.sun_azimuth,
                         sun_elevation_deg=args.sun_elevation, start=args.start, goal=args.goal)


def exit_status(command: str, scenario: Scenario, results: list[PlanResult]) -> int:
    """Report searches that stopped with an error (2) or found no path (1) on stderr; else 0."""
    errors = [f"{r.algorithm}: {r.extra['error']}" for r in results if "error" in r.extra]
    for line in errors:
        print(f"rover {command}: error: {line}", file=sys.stderr)
    if errors:
        return 2
    missing = [r.algorithm for r in results if not r.found]
    if missing:
        print(f"rover {command}: goal {scenario.goal} is unreachable from start {scenario.start} "
              f"({', '.join(missing)})", file=sys.stderr)
        return 1
    return 0


def add_parallel_arguments(parser: argparse.ArgumentParser) -> None:
    """``--workers --backend --address`` (shared with ``rover reproduce``)."""
    parser.add_argument("--workers", "-w", type=int, default=None, metavar="W",
                        help="parallel workers (default: the CPU count; 1 runs in this process)")
    parser.add_argument("--backend", choices=("local", "ray"), default="local",
                        help="local processes (default) or Ray (extra 'cluster')")
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="Ray cluster address (with --backend ray; default: a local Ray instance)")
    parser.add_argument("--time-limit", type=float, default=None, metavar="S",
                        help="stop after S seconds, keeping the finished items (a rerun goes on)")


def add_time_limit_argument(parser: argparse.ArgumentParser) -> None:
    """``--time-limit S`` of ``rover plan`` and ``rover run``: a bound on each search."""
    parser.add_argument("--time-limit", type=float, default=None, metavar="S",
                        help="stop any search that runs longer than S seconds (it is reported as an "
                        "error, exit 2; the other algorithms' results are kept)")


def default_workers(workers: int | None) -> int:
    """``--workers`` or the CPU count."""

    if workers is None:
        return max(1, os.cpu_count() or 1)
    return workers


#: The signal that stopped the command (SIGINT unless :func:`sigterm_as_interrupt` saw a SIGTERM).
stopped_by = {"signal": signal.SIGINT}


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Treat SIGTERM like Ctrl-C (``KeyboardInterrupt``: worker processes are stopped, files are
    finished, the command exits ``128 + 15``). :func:`sim.cli.main` wraps every command in it."""

    def handler(signum: int, frame: Any) -> None:
        stopped_by["signal"] = signal.SIGTERM
        raise KeyboardInterrupt("terminated (SIGTERM)")

    import threading

    if threading.current_thread() is not threading.main_thread():  # signals are the main thread's
        yield
        return
    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def progress_bar(description: str, enabled: bool = True) -> Iterator[Callable[[int, int, str | None], None]]:
    """A rich progress bar on stderr (items done, rate, time left): a ``run_sweep`` progress callback.

    Disabled (``enabled=False``, e.g. stderr is not a terminal), the callback does nothing and rich
    is not imported."""
    if not enabled:
        yield lambda done, total, item_id: None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        ProgressColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.text import Text

    class RateColumn(ProgressColumn):
        """Items per second (or seconds per item when slower than one a second)."""

        def render(self, task: Any) -> Text:
            speed = task.finished_speed or task.speed
            if not speed:
                return Text("-- item/s")
            return Text(f"{speed:.2f} item/s" if speed >= 1 else f"{1 / speed:.1f} s/item")

    console = Console(file=sys.stderr)
    bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), RateColumn(),
                   TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn(), console=console,
                   transient=False)
    task = bar.add_task(description, total=None)
    state = {"start": None}

    def update(done: int, total: int, item_id: str | None) -> None:
        if state["start"] is None:  # items already in the results file do not count for the rate
            state["start"] = done
            bar.update(task, total=total - done, completed=0)
        else:
            bar.update(task, completed=done - state["start"])

    with bar:
        yield update
