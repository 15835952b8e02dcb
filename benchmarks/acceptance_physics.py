"""Acceptance of the physics validation: planned vs simulated on ``mars`` and paper-sim environments.

For every scenario and algorithm: plan, drive every path in MuJoCo, and report the outcome, the
energy error ``planned / electrical - 1`` and the incidence error ``planned - simulated``.
Acceptance: every path ``reached`` with no rock contact, ``|energy error| <= 10 %``,
``|incidence error| <= 0.03``.

``--per-gravity`` plans with the coefficients that ``rover calibrate`` fitted at the scenario's
gravity (``by_gravity`` in ``planner/data/calibration.json``) instead of the default ``params``.

Usage::

    python benchmarks/acceptance_physics.py                      # mars + paper-sim:0,10,...,70 + 1,11
    python benchmarks/acceptance_physics.py --paper 0 10 20 --algorithms astar-po --json out.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time

import numpy as np

from planner.plan import plan, prepare
from planner.scenarios import load_scenario
from sim.physics.calibrate import calibrated_rover
from sim.physics.episode import run_episode


def main() -> int:
    """Run the acceptance measurement and print one line per path and a summary."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paper", type=int, nargs="*", default=[0, 10, 20, 30, 40, 50, 60, 70, 1, 11])
    ap.add_argument("--no-mars", action="store_true")
    ap.add_argument("--mars-seeds", type=int, nargs="*", default=[0], help="rock layouts of mars")
    ap.add_argument("--algorithms", nargs="*", default=["astar-norm", "astar-po"])
    ap.add_argument("--per-gravity", action="store_true")
    ap.add_argument("--json", default=None, metavar="FILE")
    args = ap.parse_args()
    specs = [] if args.no_mars else [("mars", s) for s in args.mars_seeds]
    specs += [(f"paper-sim:{k}", 0) for k in args.paper]
    rows = []
    t0 = time.time()
    for spec, seed in specs:
        sc0 = load_scenario(spec, seed=seed)
        sc = (dataclasses.replace(sc0, rover=calibrated_rover(sc0.rover, sc0.gravity_mps2))
              if args.per_gravity else sc0)
        problem = prepare(sc)
        seen: dict[tuple, dict] = {}
        for alg in args.algorithms:
            res = plan(problem, alg)
            for k, p in enumerate(res.paths):
                if p.cells not in seen:
                    t = time.time()
                    tr = run_episode(sc, np.array(p.cells), alg, k)
                    e_err = p.energy_j / tr.electrical_energy_j - 1 if tr.electrical_energy_j > 0 else math.nan
                    i_err = (p.solar_incidence - tr.solar_incidence_distance
                             if p.solar_incidence is not None and tr.solar_incidence_distance is not None
                             else math.nan)
                    seen[p.cells] = {
                        "scenario": spec, "seed": seed, "algorithm": alg, "path_index": k, "outcome": tr.outcome,
                        "rock_contacts": tr.rock_contacts, "max_tilt_deg": round(tr.max_tilt_deg, 1),
                        "length_m": round(p.length_m, 2), "planned_energy_j": round(p.energy_j, 1),
                        "electrical_energy_j": round(tr.electrical_energy_j, 1),
                        "energy_error": round(e_err, 4), "incidence_error": round(i_err, 4),
                        "max_cross_track_m": round(tr.max_cross_track_m, 3),
                        "wall_s": round(time.time() - t, 1), "sim_s": round(tr.duration_s, 1),
                    }
                    r = seen[p.cells]
                    print(f"{spec:13s} s{seed} {alg:10s} {k} {r['outcome']:8s} rocks={r['rock_contacts']} "
                          f"L={r['length_m']:6.1f} E plan/sim={r['planned_energy_j']:7.0f}/"
                          f"{r['electrical_energy_j']:7.0f} err={100 * e_err:+5.1f}% "
                          f"inc err={i_err:+.3f} xt={r['max_cross_track_m']:.2f} wall={r['wall_s']}s",
                          flush=True)
        rows.extend(seen.values())
    ok = [r for r in rows if r["outcome"] == "reached" and r["rock_contacts"] == 0
          and abs(r["energy_error"]) <= 0.10 and abs(r["incidence_error"]) <= 0.03]
    e = np.array([r["energy_error"] for r in rows])
    i = np.array([r["incidence_error"] for r in rows])
    print(f"{len(ok)}/{len(rows)} paths pass; energy error max |.| {np.nanmax(np.abs(e)):.3f}, "
          f"mean {np.nanmean(e):+.3f}; incidence error max |.| {np.nanmax(np.abs(i)):.3f}; "
          f"wall {time.time() - t0:.0f} s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"rows": rows, "per_gravity": args.per_gravity}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
