"""``rover calibrate``: drive the generated test terrains and fit the planner's energy coefficients.

Writes ``planner/data/calibration.json`` (or ``--output``) as ``{"params": {...}, "command",
"date", "gravity_mps2", "residuals", "by_gravity", "cases"}``. ``params`` (what
``RoverParams.default()`` loads) is the fit at the gravity given by ``--gravity`` (default Mars,
the default scenario's); ``by_gravity`` holds the fit at each simulated gravity, because the
turning term of the planner (J/rad, independent of gravity) cannot serve Mars and Earth at once.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

HELP = "fit the planner's energy coefficients (rolling resistance, efficiency, turning) to MuJoCo"

GRAVITIES = {"mars": 3.721, "earth": 9.80665}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``rover calibrate``."""
    parser.add_argument("--gravity", choices=sorted(GRAVITIES), default="mars",
                        help="gravity whose fit becomes the planner's default params (default mars)")
    parser.add_argument("--output", type=Path, default=None, metavar="FILE",
                        help="where to write the calibration (default planner/data/calibration.json)")
    parser.add_argument("--dry-run", action="store_true", help="print the fit, write nothing")
    parser.add_argument("--json", action="store_true", help="print the calibration document on stdout")


def run(args: argparse.Namespace) -> int:
    """Run ``rover calibrate``."""
    import json
    import math

    from rich.console import Console
    from rich.table import Table

    from planner.rover import CALIBRATION_FILE, DESIGN_FILE, RoverParams
    from sim.physics.calibrate import calibration_cases, fit, measure
    from sim.recording.runfiles import write_json_atomic

    design = RoverParams.from_mapping(json.loads(DESIGN_FILE.read_text()))  # not the old calibration
    cases = calibration_cases(gravities=tuple(GRAVITIES.values()), rover=design)
    err = Console(stderr=True)
    with err.status(f"driving {len(cases)} calibration cases..."):
        results = measure(cases)
    fits = {}
    for name, g in GRAVITIES.items():
        tag = f"g{g:.2f}/"
        fits[name] = fit([r for r in results if r.name.startswith(tag)],
                         [c for c in cases if c.name.startswith(tag)], design)
    chosen = fits[args.gravity]
    def clean(res: dict[str, float]) -> dict[str, float | None]:
        return {k: round(v, 4) if math.isfinite(v) else None for k, v in res.items()}

    command = ("rover calibrate " + shlex.join(sys.argv[2:])).strip() if sys.argv[1:2] == ["calibrate"] \
        else "rover calibrate"
    doc = {
        "_comment": "Energy coefficients fitted by `rover calibrate` against MuJoCo (sim/calibrate.py) "
                    "at every gravity of 'by_gravity' in one run; scenarios load the fit at their "
                    "gravity (RoverParams.default(g)); 'params' is the --gravity fit.",
        "params": chosen.params,
        "gravity_mps2": GRAVITIES[args.gravity],
        "command": command,
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "residuals": clean(chosen.residuals),
        "max_abs_residual_fitted": round(chosen.max_abs_residual, 4),
        "by_gravity": {name: {"gravity_mps2": GRAVITIES[name], "params": f.params,
                              "max_abs_residual_fitted": round(f.max_abs_residual, 4),
                              "residuals": clean(f.residuals)}
                       for name, f in fits.items()},
        "cases": [{"name": r.name, "outcome": r.outcome, "length_m": r.length_m, "climb_m": r.climb_m,
                   "turn_rad": r.turn_rad, "electrical_energy_j": r.electrical_energy_j,
                   "mechanical_energy_j": r.mechanical_energy_j, "duration_s": r.duration_s}
                  for r in results],
    }
    table = Table(title=f"calibration (params from the {args.gravity} fit)")
    for col in ("case", "outcome", "electrical J", "residual", "fitted"):
        table.add_column(col, justify="left" if col in ("case", "outcome") else "right")
    for r in results:
        f = fits["mars" if r.name.startswith(f"g{GRAVITIES['mars']:.2f}") else "earth"]
        table.add_row(r.name, r.outcome, f"{r.electrical_energy_j:.1f}", f"{100 * f.residuals[r.name]:+.1f}%",
                      "yes" if r.name in f.fitted_cases else "no")
    Console(file=sys.stderr if args.json else sys.stdout).print(table)
    for name, f in fits.items():
        print(f"{name}: " + ", ".join(f"{k} = {v:.4g}" for k, v in f.params.items()), file=sys.stderr)
    if not args.dry_run:
        out = args.output if args.output is not None else CALIBRATION_FILE
        write_json_atomic(out, doc)
        print(f"wrote {out}", file=sys.stderr)
    if args.json:
        json.dump(doc, sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    return 0
