"""``rover run``: plan with each algorithm, drive every path in MuJoCo, compare planned and simulated.

Writes the ``rover.run/1`` JSON document to ``<log dir>/<run stem>.json`` after every finished
episode (an interrupted run keeps what was simulated) and, with ``--json``, to stdout at the end
(the table then goes to stderr). Identical cell paths from different algorithms are simulated
once (MuJoCo is deterministic), and with ``--jobs N`` (default: 2 where there are 2 cores)
episodes run in N worker processes; results are taken in plan order, so the output does not
depend on N. Exit status 0 when the run completes, whatever the episodes'
outcomes (a failed episode is a result); 1 when an algorithm found no path.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import multiprocessing
import os
import shlex
import signal
import sys
from pathlib import Path
from typing import Any

from planner.plan import ALGORITHMS, check_algorithms
from sim.cli.common import add_scenario_arguments, scenario_from_args

HELP = "plan, simulate every path in MuJoCo and compare planned with simulated costs"


def default_algorithms() -> list[str]:
    """``astar-norm``, ``astar-po`` and, when the Pareto search is installed, ``pareto``."""
    names = ["astar-norm", "astar-po"]
    if importlib.util.find_spec("planner.mosearch") is not None:
        names.append("pareto")
    return names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``rover run``."""
    add_scenario_arguments(parser)
    parser.add_argument("--algorithm", "-a", action="append", default=None, metavar="NAME",
                        help=f"algorithm to run, repeatable ({', '.join(ALGORITHMS)}); "
                        "default: astar-norm astar-po pareto")
    parser.add_argument("--json", action="store_true",
                        help="print the rover.run/1 JSON document on stdout (the table goes to stderr)")
    parser.add_argument("--log-dir", type=Path, default=None, metavar="DIR",
                        help="folder of the run's .json (and .rrd) files (default: logs/)")
    parser.add_argument("--no-log", action="store_true", help="do not write the rerun .rrd recording")
    parser.add_argument("--model", type=Path, default=None, metavar="FILE",
                        help="rover MJCF model (default: models/rover.xml)")
    parser.add_argument("--max-paths", type=int, default=None, metavar="N",
                        help="simulate at most N paths per algorithm (default: all)")
    parser.add_argument("--default-calibration", action="store_true",
                        help="plan with the calibration file's top-level energy coefficients (the "
                        "Mars fit) instead of the fit at the scenario's gravity")
    parser.add_argument("--jobs", "-j", type=int, default=None, metavar="N",
                        help="episodes simulated in parallel (default: min(2, CPU count))")
    parser.add_argument("--all-rocks", action="store_true",
                        help="build every rock, not only those within 3 cells of the path")


def print_table(comparisons: list[Any], title: str, stream: Any) -> None:
    """The planned-vs-simulated table (rich)."""
    from rich.console import Console
    from rich.table import Table

    from sim.experiments.compare import TABLE_COLUMNS, table_rows

    table = Table(title=title)
    for col in TABLE_COLUMNS:
        table.add_column(col, justify="left" if col in ("algorithm", "outcome") else "right")
    for row in table_rows(comparisons):
        table.add_row(*row)
    Console(file=stream, width=None if stream.isatty() else 160).print(table)


def run(args: argparse.Namespace) -> int:
    """Run ``rover run``; see the module docstring."""
    import dataclasses

    import numpy as np
    from rich.console import Console

    from planner.errors import InputError
    from planner.rover import RoverParams
    from sim import LOGS_DIR
    from sim.cli.plan import exit_status, run_plans
    from sim.experiments.compare import Comparison, run_document, summary_markdown
    from sim.experiments.runfiles import ensure_log_dir, run_stem, write_json_atomic
    from sim.physics.calibrate import FITTED
    from sim.physics.episode import EpisodeConfig
    from sim.physics.scene import check_model_matches, load_rover_spec
    from sim.recording.session import RunRecording, check_rerun_enabled, recording_path

    algorithms = check_algorithms(args.algorithm or default_algorithms())
    if args.max_paths is not None and args.max_paths < 1:
        raise InputError(f"--max-paths must be at least 1, got {args.max_paths}")
    jobs = args.jobs if args.jobs is not None else min(2, os.cpu_count() or 1)
    if jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {jobs}")
    scenario = scenario_from_args(args)
    if args.default_calibration:  # scenarios load the fit at their gravity; this undoes it
        top = RoverParams.default()
        rover = RoverParams.from_mapping({k: getattr(top, k) for k in FITTED}, base=scenario.rover)
        scenario = dataclasses.replace(scenario, rover=rover)
    # a bad model, or one that does not weigh what the planner assumes, is bad input, before any work
    check_model_matches(load_rover_spec(args.model), scenario.rover, args.model)
    log_dir = ensure_log_dir(args.log_dir if args.log_dir is not None else LOGS_DIR)
    stem = run_stem(args.scenario, scenario.seed)
    json_path = log_dir / f"{stem}.json"
    command = "rover run " + shlex.join(sys.argv[2:]) if sys.argv[1:2] == ["run"] else None
    config = EpisodeConfig(rock_margin_cells=None if args.all_rocks else 3)
    err = Console(stderr=True)
    table_stream = sys.stderr if args.json else sys.stdout

    # The recording receives the plans, each finished EpisodeTrace and the summary, and is
    # closed with the run's status (also on Ctrl-C and on failure) so the .rrd is always complete.
    if not args.no_log:
        check_rerun_enabled()  # RERUN=off would silently drop the recording: refuse it
    rrd = None if args.no_log else recording_path(log_dir, stem)
    recording = RunRecording(rrd, scenario=scenario, algorithms=algorithms)

    comparisons: list[Comparison] = []
    plans_json: list[dict[str, Any]] = []

    def document(complete: bool) -> dict[str, Any]:
        return run_document(scenario, comparisons, plans=plans_json, complete=complete,
                            command=command, extra={"log_json": str(json_path)},
                            recording=None if rrd is None else str(rrd))

    status = "failed"
    episodes: _Episodes | None = None
    try:
        results = run_plans(scenario, algorithms, args.corner_cutting)
        # every planned path (cells and predicted metrics) is in the JSON before any simulation,
        # so an interrupted or failed run still has all the plans
        plans_json.extend(r.to_dict() for r in results)
        recording.log_plans(results)
        write_json_atomic(json_path, document(False))
        todo = []  # (algorithm, k, path metrics), in plan order
        for r in results:
            todo += [(r.algorithm, k, p) for k, p in
                     enumerate(r.paths if args.max_paths is None else r.paths[: args.max_paths])]
        episodes = _Episodes(jobs if len({p.cells for _, _, p in todo}) > 1 else 1)
        for alg, k, p in todo:
            episodes.submit(p.cells, (scenario, np.array(p.cells), alg, k, config, args.model))
        cache: dict[tuple[tuple[int, int], ...], Any] = {}
        for index, (alg, k, p) in enumerate(todo):
            trace = cache.get(p.cells)
            if trace is None:
                with err.status(f"simulating {alg} path {k} ({p.length_m:.0f} m)..."):
                    trace = episodes.result(p.cells)
                cache[p.cells] = trace
            else:
                trace = _relabel(trace, alg, k)
            comparisons.append(Comparison(alg, k, p, trace))
            recording.log_episode(index, trace)
            write_json_atomic(json_path, document(False))
        episodes.close()
        recording.log_summary(summary_markdown(scenario, comparisons))
        doc = document(True)
        write_json_atomic(json_path, doc)
        status = "complete"
    except KeyboardInterrupt:
        write_json_atomic(json_path, document(False))
        status = "interrupted"
        kept = f"{json_path}" + ("" if rrd is None else f" and {rrd}")
        print(f"rover run: interrupted after {len(comparisons)} episode(s); kept {kept}", file=sys.stderr)
        raise
    finally:
        if episodes is not None:
            episodes.close(terminate=True)
        recording.close(status=status)

    rows, cols = scenario.costmap.shape
    title = (f"{scenario.name} (seed {scenario.seed}): {rows}x{cols} cells, "
             f"g = {scenario.gravity_mps2:g} m/s^2, planned vs simulated")
    print_table(comparisons, title, table_stream)
    print(f"run log: {json_path}", file=sys.stderr)
    if rrd is not None:
        print(f"recording: {rrd}\nopen it with: rerun {shlex.quote(str(rrd))}", file=sys.stderr)
    if args.json:
        json.dump(doc, sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    return exit_status("run", scenario, results)


def _relabel(trace: Any, algorithm: str, path_index: int) -> Any:
    """The same episode under another algorithm's label."""
    import dataclasses

    return dataclasses.replace(trace, algorithm=algorithm, path_index=path_index)


def _ignore_sigint() -> None:
    """Worker initializer: Ctrl-C is the parent's to handle (it terminates the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _episode_job(job: tuple[Any, ...]) -> Any:
    """Run one episode in a worker process."""
    from sim.physics.episode import run_episode

    scenario, cells, algorithm, k, config, model = job
    return run_episode(scenario, cells, algorithm, k, config, model_path=model)


class _Episodes:
    """Episodes keyed by their cell path: computed on demand (``jobs == 1``) or in worker processes."""

    def __init__(self, jobs: int) -> None:
        self._jobs: dict[Any, tuple[Any, ...]] = {}
        self._async: dict[Any, Any] = {}
        self._pool = (multiprocessing.get_context("spawn").Pool(jobs, initializer=_ignore_sigint)
                      if jobs > 1 else None)

    def submit(self, key: Any, job: tuple[Any, ...]) -> None:
        """Queue the episode ``job`` under ``key`` (a repeated key is simulated once)."""
        if key in self._jobs:
            return
        self._jobs[key] = job
        if self._pool is not None:
            self._async[key] = self._pool.apply_async(_episode_job, (job,))

    def result(self, key: Any) -> Any:
        """The episode's trace (waits for its worker, or runs it here)."""
        if self._pool is not None:
            return self._async[key].get()
        from sim.physics import episode  # looked up at call time (tests replace run_episode)

        scenario, cells, algorithm, k, config, model = self._jobs[key]
        return episode.run_episode(scenario, cells, algorithm, k, config, model_path=model)

    def close(self, terminate: bool = False) -> None:
        """Stop the workers (``terminate``: without waiting for running episodes)."""
        if self._pool is None:
            return
        if terminate:
            self._pool.terminate()
        else:
            self._pool.close()
        self._pool.join()
        self._pool = None
