"""Does physics rank the Pareto front's paths as the planner does? For a ``rover.run/1`` JSON (from
``rover run SCENARIO -a pareto``): the pairs of front paths whose simulated electrical energies are in
the order of the front's own energy objective.

    rover run mars -a pareto --no-log --log-dir /tmp/front
    python -m benchmarks.front_order /tmp/front/mars_seed0_*.json
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_json", type=Path)
    args = ap.parse_args()
    doc = json.loads(args.run_json.read_text())
    front = next(p for p in doc["plans"] if p["algorithm"] == "pareto")
    j = front["objectives"].index("energy")
    planned = [v[j] for v in front["front_objectives"]]
    simulated = [e["simulated"]["electrical_energy_j"] for e in doc["episodes"] if e["algorithm"] == "pareto"]
    pairs = list(itertools.combinations(range(len(simulated)), 2))
    same = sum((planned[a] < planned[b]) == (simulated[a] < simulated[b]) for a, b in pairs)
    for k, (p, s) in enumerate(zip(planned, simulated, strict=False)):
        print(f"front path {k}: objective energy {p:.0f} J, simulated electrical {s:.0f} J")
    print(f"pairs in the same order: {same} of {len(pairs)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
