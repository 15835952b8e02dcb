"""``rover plan``: plan on a scenario with one or more algorithms; print a table or JSON.

With ``--algorithm pareto`` the exact Pareto set over ``--objectives`` is computed (or an
epsilon-approximate one with ``--epsilon``), and every single-path result of the same run is judged
against it: on the front or dominated (by which front paths, by how much per objective) and its
share of the front's hypervolume. The table mode prints that side by side; the JSON gives each
single-path result ``"dominated_by": [index, ...]`` and a ``"pareto"`` judgement object.
``--plot FILE.png`` draws the front in objective space and the paths on the map.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import InputError
from planner.mosearch import check_objectives
from planner.objectives import path_objectives
from planner.pareto import Judgement, judge_results
from planner.plan import ALGORITHMS, PlanResult, SearchProblem, check_algorithms, prepare
from planner.scenarios import Scenario
from sim.cli.common import (
    add_scenario_arguments,
    add_time_limit_argument,
    exit_status,
    scenario_from_args,
)

HELP = "plan paths on a scenario (no simulation)"
DEFAULT_ALGORITHMS = ("astar", "astar-norm", "astar-po")
DEFAULT_OBJECTIVES = ("length", "energy")
#: Single objectives ``astar --cost`` minimises.
COSTS = ("length", "energy", "climb", "solar")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``rover plan``."""
    add_scenario_arguments(parser)
    parser.add_argument("--algorithm", "-a", action="append", default=None, metavar="NAME",
                        help=f"algorithm to run, repeatable ({', '.join(ALGORITHMS)}); "
                        f"default: {' '.join(DEFAULT_ALGORITHMS)}")
    parser.add_argument("--json", action="store_true", help="print one rover.plan/1 JSON document")
    parser.add_argument("--objectives", default=None, metavar="LIST",
                        help="pareto: comma-separated objectives from length, energy, solar, climb "
                        f"(default {','.join(DEFAULT_OBJECTIVES)})")
    parser.add_argument("--epsilon", type=float, default=None, metavar="E",
                        help="pareto: epsilon-approximate front (each objective but the first within "
                        "a factor 1+E); default exact")
    parser.add_argument("--max-labels", type=int, default=None, metavar="N",
                        help="pareto: stop with an error after N labels (default: as many as fit in "
                        "--memory-fraction of the available memory)")
    parser.add_argument("--memory-fraction", type=float, default=None, metavar="F",
                        help="pareto: share of the available memory the search may take, 0 < F <= 1 (default 0.5)")
    parser.add_argument("--plot", type=Path, default=None, metavar="FILE.png",
                        help="draw the front in objective space and the paths on the map")
    parser.add_argument("--cost", choices=COSTS, default=None,
                        help="astar: the one objective to minimise (default length; energy is heading-aware: "
                        "turns are part of it)")
    add_time_limit_argument(parser)


def plan_document(scenario: Scenario, results: list[PlanResult],
                  judgements: dict[str, Judgement] | None = None, complete: bool = True) -> dict[str, Any]:
    """The ``rover.plan/1`` JSON document.

    With ``judgements`` (from :func:`planner.pareto.judge_results`), each judged single-path
    result gains ``dominated_by`` (front path indices, empty when on the front) and ``pareto``
    (the whole judgement, objectives keyed by name). An interrupted run (``complete=False``) has
    the finished searches only and ``"complete": false``.
    """
    rows, cols = scenario.costmap.shape
    out = []
    front_names = next((r.extra["objectives"] for r in results if "front_objectives" in r.extra), None)
    for r in results:
        d = r.to_dict()
        if judgements and r.algorithm in judgements:
            j = judgements[r.algorithm]
            d["dominated_by"] = list(j.dominated_by)
            d["pareto"] = j.to_dict(front_names)
        out.append(d)
    doc = {
        "schema": "rover.plan/1",
        "scenario": scenario.name,
        "grid": {"rows": rows, "cols": cols, "cell_size_m": scenario.costmap.cell_size_m},
        "start": list(scenario.start),
        "goal": list(scenario.goal),
        "results": out,
    }
    if not complete:
        doc["complete"] = False
    return doc


def _fmt(v: float | None, nd: int = 2) -> str:
    return "-" if v is None else f"{v:.{nd}f}"


def print_table(scenario: Scenario, results: list[PlanResult]) -> None:
    """Readable table: one row per path (one per algorithm for single-path algorithms)."""
    from rich.console import Console
    from rich.table import Table

    rows, cols = scenario.costmap.shape
    title = (f"{scenario.name}: {rows}x{cols} cells of {scenario.costmap.cell_size_m:g} m, "
             f"start {scenario.start} -> goal {scenario.goal}")
    table = Table(title=title)
    for col in ("algorithm", "path", "length m", "steps", "mean elev", "solar inc", "energy J",
                "climb m", "max slope°", "expansions", "time s"):
        table.add_column(col, justify="left" if col in ("algorithm", "path") else "right")
    for r in results:
        if not r.found:
            table.add_row(r.algorithm, "none", *["-"] * 7, str(r.expansions), f"{r.time_s:.4f}")
            continue
        for k, p in enumerate(r.paths):
            table.add_row(
                r.algorithm if k == 0 else "", str(k), _fmt(p.length_m), str(p.steps),
                _fmt(p.mean_elevation, 3), _fmt(p.solar_incidence, 3), _fmt(p.energy_j, 1),
                _fmt(p.climb_m), _fmt(p.max_slope_deg, 1),
                str(r.expansions) if k == 0 else "", f"{r.time_s:.4f}" if k == 0 else "",
            )
    Console(width=None if sys.stdout.isatty() else 150).print(table)


def _pct(x: float | None) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{100 * x:+.1f}%"


def print_judgements(results: list[PlanResult], judgements: dict[str, Judgement]) -> None:
    """Side-by-side table: each single path against the Pareto front of the same run."""
    from rich.console import Console
    from rich.table import Table

    front = next(r for r in results if "front_objectives" in r.extra)
    names = front.extra["objectives"]
    kind = "exact" if front.extra["exact"] else f"epsilon {front.extra['epsilon']:g}"
    ref = ", ".join(f"{v:.4g}" for v in front.extra["reference_point"])
    table = Table(title=(f"single paths against the Pareto front ({kind}, {len(front.paths)} paths over "
                         f"{', '.join(names)}; hypervolume {front.extra['hypervolume']:.4g} w.r.t. ({ref}))"))
    table.caption = ("objective values are sums of the per-move cost tables the front was searched on "
                     "(energy includes the turns, as energy_j does); worse = path minus best dominator")
    for col in ("algorithm", *names, "on front", "dominated by", "best dominator", *[f"worse {n}" for n in names],
                "HV share"):
        table.add_column(col, justify="left" if col == "algorithm" else "right")
    for alg, j in judgements.items():
        dom = "-" if not j.dominated_by else f"{len(j.dominated_by)} path(s)"
        best = "-" if j.best_dominator is None else f"#{j.best_dominator}"
        worse = ["-"] * len(names) if j.margins is None else [
            f"{m:.3g} ({_pct(r)})" for m, r in zip(j.margins, j.relative_margins, strict=True)]
        on = f"yes (#{j.front_index})" if j.on_front else "no"
        table.add_row(alg, *[f"{v:.4g}" for v in j.point], on, dom, best, *worse, f"{100 * j.hypervolume_share:.1f}%")
    Console(width=None if sys.stdout.isatty() else 180).print(table)


def pareto_options(args: argparse.Namespace, algorithms: list[str], problem: SearchProblem) -> dict[str, Any]:
    """Options of the ``pareto`` search from the command line (``InputError`` when misplaced)."""
    if "pareto" not in algorithms:
        for opt, value in (("--epsilon", args.epsilon), ("--max-labels", args.max_labels),
                           ("--memory-fraction", args.memory_fraction)):
            if value is not None:
                raise InputError(f"{opt} applies to the pareto algorithm (add --algorithm pareto)")
        if args.objectives is not None and args.plot is None:
            raise InputError("--objectives applies to the pareto algorithm and --plot (add --algorithm pareto)")
        return {}
    names = check_objectives(",".join(DEFAULT_OBJECTIVES) if args.objectives is None else args.objectives,
                             problem.tables)
    return {"objectives": names, "epsilon": args.epsilon, "max_labels": args.max_labels,
            "memory_fraction": args.memory_fraction}


def write_plot(path: Path, problem: SearchProblem, results: list[PlanResult], objectives: str | None) -> None:
    """The ``--plot`` figure: the front (if any) and the single paths, in objective space and on the map."""
    from sim.recording.figures import plot_front

    front = next((r for r in results if "front_objectives" in r.extra), None)
    if front is not None:
        names = tuple(front.extra["objectives"])
        vectors = np.array(front.extra["front_objectives"], dtype=float).reshape(-1, len(names))
        front_paths = [np.array(p.cells) for p in front.paths]
    else:
        names = check_objectives(",".join(DEFAULT_OBJECTIVES) if objectives is None else objectives,
                                 problem.tables)
        vectors, front_paths = np.zeros((0, len(names))), []
    singles = {}
    for r in results:
        if r is front or not r.found or "front_objectives" in r.extra:
            continue
        cells = np.array(r.paths[0].cells)
        singles[r.algorithm] = (path_objectives(cells, problem.tables, names, problem.width), cells)
    plot_front(path, problem.scenario, names, vectors, front_paths, singles)


def _print_results(args: argparse.Namespace, scenario: Scenario, results: list[PlanResult],
                   judgements: dict[str, Judgement], complete: bool = True) -> None:
    if args.json:
        json.dump(plan_document(scenario, results, judgements, complete), sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
        sys.stdout.flush()
    else:
        print_table(scenario, results)
        if judgements:
            print_judgements(results, judgements)


def run(args: argparse.Namespace) -> int:
    """Run ``rover plan``; exit 0 when every algorithm found a path, 1 when the goal is unreachable.

    Each search runs in a child process (:func:`sim.experiments.workers.guarded_plan_all`): Ctrl-C
    or SIGTERM prints the finished searches and exits 130; ``--time-limit S`` stops a search after
    S seconds (one line, exit 2, the other searches kept).
    """
    from sim.experiments.workers import SearchInterrupted, check_time_limit, guarded_plan_all

    check_time_limit(args.time_limit)
    algorithms = check_algorithms(args.algorithm or list(DEFAULT_ALGORITHMS))
    scenario = scenario_from_args(args)
    problem = prepare(scenario, args.corner_cutting)
    options = {"pareto": pareto_options(args, algorithms, problem)}
    if args.cost is not None:
        if "astar" not in algorithms:
            raise InputError("--cost applies to the astar algorithm (add --algorithm astar)")
        options["astar"] = {"cost": args.cost}
    if args.plot is not None:
        if args.plot.is_dir():
            raise InputError(f"cannot write the plot {args.plot}: it is a folder, give a .png file name")
        if not args.plot.parent.is_dir():
            raise InputError(f"cannot write the plot {args.plot}: folder {args.plot.parent} does not exist")
    try:
        results = guarded_plan_all(problem, algorithms, options, args.time_limit)
    except SearchInterrupted as exc:
        if exc.results:
            _print_results(args, scenario, exc.results, {}, complete=False)
        raise KeyboardInterrupt(f"finished: {', '.join(r.algorithm for r in exc.results) or 'none'}") from None
    judgements = judge_results(problem, results)
    _print_results(args, scenario, results, judgements)
    if args.plot is not None:  # after the results are out: a failing plot loses nothing
        write_plot(args.plot, problem, results, args.objectives)
    return exit_status("plan", scenario, results)
