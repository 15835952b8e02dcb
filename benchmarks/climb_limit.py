"""What the rover can drive over, measured in MuJoCo: a straight drive across level ground into one
rock of height h, under the belly (on the centre line) or under the left wheels, at Mars and Earth
gravity. It checks the drivable limit of :func:`sim.world.truth.drivable_step_limit_m` (0.1 m).

    python -m benchmarks.climb_limit
"""

from __future__ import annotations

import numpy as np

from planner.rover import EARTH_GRAVITY_MPS2, MARS_GRAVITY_MPS2
from planner.scenarios import from_arrays
from sim.physics.episode import EpisodeConfig, run_episode
from sim.world.truth import WorldParams, build_ground_truth

HEIGHTS_M = (0.05, 0.07, 0.08, 0.09, 0.10, 0.12)
COLS = 12


def main() -> int:
    cells = np.array([(2, c) for c in range(COLS)])
    for gravity in (MARS_GRAVITY_MPS2, EARTH_GRAVITY_MPS2):
        sc = from_arrays("flat", np.zeros((5, COLS), dtype=bool), np.zeros((5, COLS)), 1.0, start=(2, 0),
                         goal=(2, COLS - 1), slope_limit=False, gravity_mps2=gravity)
        exact = build_ground_truth(sc, WorldParams(model="rough", dem_error_rms_m=0.0, roughness_rms_m=0.0,
                                                   rock_k=0.0))
        for where, dy in (("under the belly", 0.0), ("under the left wheels", sc.rover.track_m / 2)):
            row = []
            for h in HEIGHTS_M:
                truth = exact.with_rocks([(5.5, 2.5 + dy, max(2 * h, 0.25), h)])
                trace = run_episode(sc, cells, "climb", 0, EpisodeConfig(), truth=truth)
                row.append(f"{h:.2f} m {'passes' if trace.outcome == 'reached' else trace.outcome}")
            print(f"g = {gravity:.2f}, rock {where}: " + ", ".join(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
