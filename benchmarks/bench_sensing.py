"""Cost of one range scan: the numba ray march of ``sim.world.sensing`` against ``mujoco.mj_multiRay``.

For heightfields of 101x101, 201x201 and 401x401 vertices (Mars-like maps of 25, 50 and 100 cells of
1 m, vertices every 0.25 m, relief scaled with the map so slopes stay Mars-like, rocks k = 0.05),
the same rays (the default 60 x 30 fan from the map centre) are cast by both; MuJoCo's model holds
the heightfield and the rock ellipsoids within range (``--all-rocks``: every rock). Prints rays
per scan, microseconds per ray, the ratio MuJoCo / numba, the agreement of the hit distances and
the time of one ``BeliefMap.integrate``. Run: ``python -m benchmarks.bench_sensing``.
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

from benchmarks.common import best_of
from planner.scenarios import MARS_RELIEF_M, MARS_SHAPE, mars
from sim.world.belief import BeliefMap
from sim.world.mjrays import mujoco_ray_distances, ray_model
from sim.world.sensing import RangeSensor, scan
from sim.world.truth import WorldParams, build_ground_truth

YAW_RAD = 0.7


def main() -> None:
    """Run the benchmark."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--all-rocks", action="store_true", help="put every rock in the MuJoCo model")
    ap.add_argument("--k", type=float, default=0.05)
    args = ap.parse_args()
    sensor = RangeSensor()
    print(f"rays per scan: {sensor.n_rays} ({sensor.n_azimuth} x {sensor.n_elevation}), range {sensor.range_m} m")
    print(f"{'vertices':>10} {'rocks':>6} {'numba us/ray':>13} {'mujoco us/ray':>14} {'ratio':>6} "
          f"{'numba ms/scan':>14} {'mujoco ms/scan':>15} {'max |dd| m':>11} {'hits agree':>11} {'belief ms':>10}")
    for cells in (25, 50, 100):
        sc = mars(shape=(cells, cells), relief_m=MARS_RELIEF_M * cells / MARS_SHAPE[0])
        truth = build_ground_truth(sc, WorldParams.mars(rock_k=args.k), seed=0)
        pose = np.array([cells / 2 + 0.5, cells / 2 + 0.5])
        scan(truth, pose, YAW_RAD, sensor=sensor)  # compile / warm up
        t_nb, res = best_of(lambda truth=truth, pose=pose: scan(truth, pose, YAW_RAD, sensor=sensor), args.repeat)
        model, _ = ray_model(truth, None if args.all_rocks else pose, None if args.all_rocks else sensor.range_m)
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        t_mj, (dist, _) = best_of(lambda model=model, data=data, res=res: mujoco_ray_distances(
            model, data, res.origin, res.directions, sensor.range_m), args.repeat)
        both = (dist >= 0) & res.hit
        agree = float(np.mean((dist >= 0) == res.hit))
        maxerr = float(np.max(np.abs(dist[both] - res.distance_m[both]))) if both.any() else float("nan")
        belief = BeliefMap.from_scenario(sc)
        t_bel, _ = best_of(lambda belief=belief, res=res: belief.integrate(res), 5)
        n = sensor.n_rays
        print(f"{truth.height_m.shape[0]:>4}x{truth.height_m.shape[1]:<5} {model.ngeom - 1:>6} "
              f"{t_nb / n * 1e6:>13.2f} {t_mj / n * 1e6:>14.2f} {t_mj / t_nb:>6.1f} {t_nb * 1e3:>14.2f} "
              f"{t_mj * 1e3:>15.2f} {maxerr:>11.2e} {agree:>11.4f} {t_bel * 1e3:>10.2f}")


if __name__ == "__main__":
    main()
