"""``rover run``: plan with each algorithm, drive every path in MuJoCo, compare planned and simulated.

The work is :func:`sim.experiments.pipeline.run_pipeline`; this module prints, and keeps the files.
Writes the ``rover.run/1`` JSON document to ``<log dir>/<run stem>.json`` after every finished
episode (an interrupted run keeps what was simulated) and, with ``--json``, to stdout at the end
(the table then goes to stderr). With ``--jobs N`` (default: 2 where there are 2 cores) episodes
run in N worker processes; the output does not depend on N. Exit status 0 when the run completes, whatever the episodes'
outcomes (a failed episode is a result); 1 when an algorithm found no path; 2 when a search stopped
at its memory bound or at ``--time-limit S`` (each search runs in a child process, see
:mod:`sim.experiments.workers`). Ctrl-C (130) and SIGTERM (143) keep the finished plans and
episodes in the JSON (``"complete": false``) and a finished ``.rrd``.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import json
import os
import shlex
import sys
from pathlib import Path
from typing import Any

from planner.plan import ALGORITHMS, check_algorithms
from sim.cli.common import add_scenario_arguments, add_time_limit_argument, exit_status, scenario_from_args
from sim.experiments.pipeline import RunObserver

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
                        help="folder of the run's .json (and .rrd) files (default: the checkout's logs/, else ./logs)")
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
    parser.add_argument("--world", choices=("map", "rough"), default=None,
                        help="what the rover drives: the planner's map (map, default) or a ground truth with "
                        "DEM error, roughness and hidden rocks (rough; default: the scenario file's [world] model)")
    parser.add_argument("--replan", action=argparse.BooleanOptionalAction, default=True,
                        help="in a rough world, sense and replan when the belief blocks the path "
                        "(default; --no-replan drives the first plan blind)")
    parser.add_argument("--world-seed", type=int, default=None, metavar="N",
                        help="seed of the ground truth (default: the scenario file's, else the scenario's seed)")
    from sim.recording.session import add_live_arguments

    add_live_arguments(parser)  # --connect [ADDR], --serve-web
    add_time_limit_argument(parser)


def check_model_file(path: Path | None) -> None:
    """``--model`` names a readable file (checked before MuJoCo opens it: MuJoCo would leave a
    ``MUJOCO_LOG.TXT`` in the working folder)."""
    from planner.errors import InputError, require_file

    if path is None:
        return
    if not os.access(require_file(path, "model file"), os.R_OK):
        raise InputError(f"model file {path} is not readable")


def print_table(comparisons: list[Any], title: str, stream: Any) -> None:
    """The planned-vs-simulated table (rich)."""
    from rich.console import Console
    from rich.table import Table

    from sim.experiments.compare import table_columns, table_rows

    table = Table(title=title)
    for col in table_columns(comparisons):
        table.add_column(col, justify="left" if col in ("algorithm", "outcome") else "right")
    for row in table_rows(comparisons):
        table.add_row(*row)
    Console(file=stream, width=None if stream.isatty() else 160).print(table)


class _RunFiles(RunObserver):
    """What ``rover run`` keeps while the pipeline runs: the JSON after every step, the recording."""

    def __init__(self, scenario: Any, json_path: Path, rrd: Path | None, command: str | None,
                 recording: Any, err: Any) -> None:
        self.scenario, self.json_path, self.rrd, self.command = scenario, json_path, rrd, command
        self.recording, self.err = recording, err
        self.plans: list[dict[str, Any]] = []
        self.comparisons: list[Any] = []
        self.world: dict[str, Any] | None = None
        self._status: Any = None

    def document(self, complete: bool) -> dict[str, Any]:
        from sim.experiments.compare import run_document

        return run_document(self.scenario, self.comparisons, plans=self.plans, complete=complete,
                            command=self.command, extra={"log_json": str(self.json_path)},
                            recording=None if self.rrd is None else str(self.rrd), world=self.world)

    def write(self, complete: bool) -> dict[str, Any]:
        from sim.recording.runfiles import write_json_atomic

        doc = self.document(complete)
        write_json_atomic(self.json_path, doc)
        return doc

    def world_built(self, truth: Any) -> None:
        from sim.experiments.pipeline import world_summary

        self.world = world_summary(truth)
        self.recording.log_truth(truth)

    def planned(self, problem: Any, results: list[Any]) -> None:
        # every planned path (cells and predicted metrics) is in the JSON before any simulation,
        # so an interrupted or failed run still has all the plans
        self.plans.extend(r.to_dict() for r in results)
        self.recording.log_plans(results)
        self.write(False)

    def simulating(self, algorithm: str, path_index: int, path: Any) -> None:
        # rich.status is imported by run() before any work: imported here, at the first episode, it
        # imports rich.table, and a Ctrl-C then (the tests send one) inside a dataclass field's
        # __set_name__ reached the command as a RuntimeError (Python 3.11 wraps it) and a traceback
        status = self.err.status(f"simulating {algorithm} path {path_index} ({path.length_m:.0f} m)...")
        try:
            status.start()
        except BaseException:  # a Ctrl-C inside start(): stopping a display started in part fails
            with contextlib.suppress(Exception):  # (rich pops a render hook it never pushed)
                status.stop()
            raise
        self._status = status

    def simulated(self, index: int, comparison: Any) -> None:
        if self._status is not None:
            self._status.stop()
            self._status = None
        self.comparisons.append(comparison)
        self.recording.log_episode(index, comparison.trace)
        self.write(False)

    def write_failed(self) -> None:
        """After a failure: the JSON with what was done (``complete: false``), or none at all when it
        cannot be written (the claimed empty file is removed)."""
        from planner.errors import InputError

        try:
            self.write(False)
        except InputError:
            if self.json_path.is_file() and self.json_path.stat().st_size == 0:
                self.json_path.unlink(missing_ok=True)

    def stop_status(self) -> None:
        if self._status is not None:
            self._status.stop()
            self._status = None


def run(args: argparse.Namespace) -> int:
    """Run ``rover run``; see the module docstring."""
    import dataclasses

    import rich.status  # noqa: F401  (now, not at the first episode: see _RunFiles.simulating)
    from rich.console import Console

    from planner.rover import RoverParams
    from sim import default_log_dir
    from sim.experiments.compare import summary_markdown
    from sim.experiments.pipeline import RunConfig, run_pipeline
    from sim.experiments.workers import SearchInterrupted, check_time_limit
    from sim.physics.calibrate import FITTED
    from sim.physics.episode import EpisodeConfig
    from sim.physics.scene import check_model_matches, load_rover_spec
    from sim.recording.rrdfile import recording_path
    from sim.recording.runfiles import claim_run_stem, ensure_log_dir
    from sim.recording.session import RunRecording, check_rerun_enabled, live_from_args
    from sim.world.truth import resolve_world

    algorithms = check_algorithms(args.algorithm or default_algorithms())
    jobs = args.jobs if args.jobs is not None else min(2, os.cpu_count() or 1)
    config = RunConfig(tuple(algorithms), corner_cutting=args.corner_cutting, judge=False,
                       max_paths=args.max_paths, jobs=jobs, model_path=args.model,
                       episode=EpisodeConfig(rock_margin_cells=None if args.all_rocks else 3),
                       guard_searches=True, search_time_limit_s=check_time_limit(args.time_limit))
    scenario = scenario_from_args(args)
    world, world_seed = resolve_world(scenario, args.world, args.world_seed)
    config = dataclasses.replace(config, world=world, world_seed=world_seed, replan=args.replan)
    if args.default_calibration:  # scenarios load the fit at their gravity; this undoes it
        top = RoverParams.default()
        rover = RoverParams.from_mapping({k: getattr(top, k) for k in FITTED}, base=scenario.rover)
        scenario = dataclasses.replace(scenario, rover=rover)
    # a bad model, or one that does not weigh what the planner assumes, is bad input, before any work
    check_model_file(args.model)
    check_model_matches(load_rover_spec(args.model), scenario.rover, args.model)
    if not args.no_log:
        check_rerun_enabled()  # RERUN=off would silently drop the recording: refuse it (before any folder)
    log_dir = ensure_log_dir(args.log_dir if args.log_dir is not None else default_log_dir())
    stem = claim_run_stem(log_dir, args.scenario, scenario.seed)  # <stem>.json created exclusively
    json_path = log_dir / f"{stem}.json"
    command = "rover run " + shlex.join(sys.argv[2:]) if sys.argv[1:2] == ["run"] else None
    err = Console(stderr=True)
    table_stream = sys.stderr if args.json else sys.stdout

    # The recording receives the plans, each finished EpisodeTrace and the summary, and is
    # closed with the run's status (also on Ctrl-C and on failure) so the .rrd is always complete.
    rrd = None if args.no_log else recording_path(log_dir, stem)
    try:
        recording = RunRecording(rrd, scenario=scenario, algorithms=algorithms, live=live_from_args(args))
    except BaseException:
        json_path.unlink(missing_ok=True)  # the claimed, still empty .json
        raise
    if recording.viewer_url is not None:
        print(f"rover run: serving the run to a browser while it goes: open {recording.viewer_url}", file=sys.stderr)
    files = _RunFiles(scenario, json_path, rrd, command, recording, err)
    status = "failed"
    try:
        outcome = run_pipeline(scenario, config, files)
        recording.log_summary(summary_markdown(scenario, files.comparisons))
        doc = files.write(True)
        status = "complete"
    except KeyboardInterrupt as exc:
        files.stop_status()
        if isinstance(exc, SearchInterrupted) and exc.results:  # the searches that finished are kept
            files.planned(None, exc.results)
        files.write(False)
        status = "interrupted"
        kept = f"{json_path}" + ("" if rrd is None else f" and {rrd}")
        raise KeyboardInterrupt(*exc.args, f"after {len(files.comparisons)} episode(s); kept {kept} "
                                f"({len(files.plans)} search result(s))") from None
    except BaseException:
        files.stop_status()
        files.write_failed()
        raise
    finally:
        files.stop_status()
        recording.close(status=status)

    rows, cols = scenario.costmap.shape
    title = (f"{scenario.name} (seed {scenario.seed}): {rows}x{cols} cells, "
             f"g = {scenario.gravity_mps2:g} m/s^2, planned vs simulated")
    print_table(list(outcome.comparisons), title, table_stream)
    print(f"run log: {json_path}", file=sys.stderr)
    if rrd is not None:
        print(f"recording: {rrd}\nopen it with: rerun {shlex.quote(str(rrd))}", file=sys.stderr)
    if args.json:
        json.dump(doc, sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    return exit_status("run", scenario, list(outcome.results))
