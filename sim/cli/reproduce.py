"""``rover reproduce``: rerun the paper's Table 1 (80 environments and the Mars case study) end to end.

Plans with ``astar``, ``astar-norm`` (the paper's A*), ``astar-po`` (A*-PO) and ``pareto``, drives
every distinct path in MuJoCo (unless ``--no-sim``), and writes into ``--out`` (default
``logs/reproduce`` or ``logs/reproduce-no-sim``; a rerun there resumes): ``rows.csv`` /
``rows.json`` (one row per environment x algorithm), ``table.md`` / ``table.csv`` (the paper's rows
beside ours, means ± std), ``claims.md``, ``reproduce.json`` and PNG figures. Prints the table and
the claims.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from sim import default_log_dir
from sim.cli.common import add_parallel_arguments, default_workers, progress_bar, sigterm_as_interrupt

HELP = "reproduce the paper's Table 1 with physics columns (paper-sim 0..79 and mars at 70/250 deg)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``rover reproduce``."""
    parser.add_argument("--runs", type=int, default=1, metavar="N",
                        help="obstacle-layout seeds per environment (0..N-1; default 1)")
    add_parallel_arguments(parser)
    parser.add_argument("--no-sim", dest="simulate", action="store_false", help="plan only (no MuJoCo)")
    parser.add_argument("--environments", default="0-79", metavar="LIST",
                        help="paper-sim environments, e.g. 0-79 (default), 0,10,20, 0-79/10 or paper-sim:0-9")
    parser.add_argument("--no-mars", dest="mars", action="store_false", help="leave out the Mars case study")
    parser.add_argument("--no-figures", dest="figures", action="store_false", help="do not draw the PNG figures")
    parser.add_argument("--world", choices=("map", "rough"), default="map",
                        help="what the rover drives: the map (default) or a hidden ground truth per item")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="output folder (default: logs/reproduce[-no-sim])")


def run(args: argparse.Namespace) -> int:
    """Run ``rover reproduce``; exit 0 when every item ran."""
    from sim.experiments.reproduce import claims_markdown, parse_environments, reproduce_spec, write_report

    spec = reproduce_spec(args.runs, parse_environments(args.environments), simulate=args.simulate,
                          mars=args.mars, world=args.world)
    out = args.out or default_log_dir() / ("reproduce" if args.simulate else "reproduce-no-sim")
    workers = default_workers(args.workers)
    with sigterm_as_interrupt(), progress_bar("reproduce", enabled=sys.stderr.isatty()) as update:
        from sim.experiments.sweep import run_sweep

        outcome = run_sweep(spec, out, workers=workers, backend=args.backend,
                            address=args.address, progress=update, time_limit_s=args.time_limit)
    command = "rover reproduce " + shlex.join(sys.argv[2:]) if sys.argv[1:2] == ["reproduce"] else None
    doc = write_report(outcome, spec, out, command=command, make_figures=args.figures,  # figures on local cores
                       workers=min(workers, os.cpu_count() or 1))
    from sim.experiments.reproduce import Claim

    sys.stdout.write((Path(out) / "table.md").read_text() + "\n")
    sys.stdout.write(claims_markdown([Claim(c["claim"], c["paper"], c["here"], c["holds"], c["margin"])
                                      for c in doc["claims"]]))
    for note in outcome.notes:
        print(f"rover reproduce: note: {note}", file=sys.stderr)
    print(f"\n{len(spec.items)} items ({outcome.computed} computed, {outcome.reused} reused); "
          f"files in {out}: {', '.join(Path(p).name for p in [doc['files']['rows_csv'], *doc['files']['figures']])}")
    return 0
