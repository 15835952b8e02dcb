"""``rover sweep FILE.toml``: run a grid of scenarios x algorithms x seeds x sun angles, resumable.

Finished items go to ``<out>/results-<fingerprint>.jsonl`` as they finish (Ctrl-C keeps them; a
rerun skips them) and all rows to ``<out>/rows.csv`` and ``<out>/rows.json`` at the end. The
progress bar (items done, rate, time left) goes to stderr.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

HELP = "run a sweep of scenarios x algorithms x seeds x sun angles from a TOML file (resumable, parallel)"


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


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``rover sweep``."""
    parser.add_argument("file", type=Path, help="sweep TOML file (see the README)")
    add_parallel_arguments(parser)
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="output folder (default: logs/sweep-<name>; reruns resume there)")
    sim = parser.add_mutually_exclusive_group()
    sim.add_argument("--no-sim", dest="simulate", action="store_false", default=None,
                     help="plan only, whatever the file says")
    sim.add_argument("--sim", dest="simulate", action="store_true", help="simulate, whatever the file says")


def default_workers(workers: int | None) -> int:
    """``--workers`` or the CPU count."""
    import os

    if workers is None:
        return max(1, os.cpu_count() or 1)
    return workers


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Treat SIGTERM like Ctrl-C while a sweep runs, so that its worker processes are stopped too
    (finished items are on disk either way)."""
    import signal

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def progress_bar(description: str, enabled: bool = True) -> Iterator[Callable[[int, int, str | None], None]]:
    """A rich progress bar on stderr (items done, rate, time left): a ``run_sweep`` progress callback."""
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
                   disable=not enabled, transient=False)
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


def run(args: argparse.Namespace) -> int:
    """Run ``rover sweep``; exit 0 when every item ran (a failed episode is a result)."""
    from sim.experiments.reproduce import write_rows
    from sim.experiments.sweep import load_sweep, run_sweep

    spec = load_sweep(args.file, simulate=args.simulate)
    out = args.out or Path("logs") / f"sweep-{spec.name}"
    with sigterm_as_interrupt(), progress_bar(f"sweep {spec.name}", enabled=sys.stderr.isatty()) as update:
        outcome = run_sweep(spec, out, workers=default_workers(args.workers), backend=args.backend,
                            address=args.address, progress=update, time_limit_s=args.time_limit)
    paths = write_rows(outcome, Path(out))
    for note in outcome.notes:
        print(f"rover sweep: note: {note}", file=sys.stderr)
    print(f"{len(spec.items)} items ({outcome.computed} computed, {outcome.reused} from {outcome.results_path}); "
          f"{len(outcome.rows)} rows -> {paths['csv']}")
    return 0
