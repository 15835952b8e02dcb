"""Arguments shared by the sub-commands (scenario, seed, sun, endpoints) and their parsing."""

from __future__ import annotations

import argparse
import sys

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
