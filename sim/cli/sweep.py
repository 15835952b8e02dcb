"""``rover sweep FILE.toml``: run a grid of scenarios x algorithms x seeds x sun angles, resumable.

Finished items go to ``<out>/results-<fingerprint>.jsonl`` as they finish (Ctrl-C keeps them; a
rerun skips them) and all rows to ``<out>/rows.csv`` and ``<out>/rows.json`` at the end. The
progress bar (items done, rate, time left) goes to stderr.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sim import default_log_dir
from sim.cli.common import add_parallel_arguments, default_workers, progress_bar, sigterm_as_interrupt

HELP = "run a sweep of scenarios x algorithms x seeds x sun angles from a TOML file (resumable, parallel)"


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


def run(args: argparse.Namespace) -> int:
    """Run ``rover sweep``; exit 0 when every item ran (a failed episode is a result)."""
    from sim.experiments.reproduce import write_rows
    from sim.experiments.sweep import load_sweep, run_sweep

    spec = load_sweep(args.file, simulate=args.simulate)
    out = args.out or default_log_dir() / f"sweep-{spec.name}"
    with sigterm_as_interrupt(), progress_bar(f"sweep {spec.name}", enabled=sys.stderr.isatty()) as update:
        outcome = run_sweep(spec, out, workers=default_workers(args.workers), backend=args.backend,
                            address=args.address, progress=update, time_limit_s=args.time_limit)
    paths = write_rows(outcome, Path(out))
    for note in outcome.notes:
        print(f"rover sweep: note: {note}", file=sys.stderr)
    print(f"{len(spec.items)} items ({outcome.computed} computed, {outcome.reused} from {outcome.results_path}); "
          f"{len(outcome.rows)} rows -> {paths['csv']}")
    return 0
