"""The ground truth as a MuJoCo model for ray casting (the reference the numba march is checked against).

The heightfield and rock ellipsoids are built exactly as :mod:`sim.world.truth` defines them, so a
future episode scene can build its world the same way: ``hfield`` vertices = ``truth.height_m``
(row 0 south, vertex ``[i, j]`` at ``(j, i) * spacing_m``), stored normalised to [0, 1] with
``size = (W s / 2, H s / 2, z range, base)`` and the geom at ``(W s / 2, H s / 2, z min)``; each rock
an ``ellipsoid`` geom with ``size = (D/2, D/2, height)`` at ``(x, y, z)``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim.world.truth import GroundTruth

#: Geom group of the rock ellipsoids (the terrain is in group 0).
ROCK_GROUP = 1


def ray_model(truth: GroundTruth, near_xy: np.ndarray | None = None, radius_m: float | None = None
              ) -> tuple[mujoco.MjModel, np.ndarray]:
    """Compile a static MuJoCo model of the ground truth.

    Parameters
    ----------
    truth
        The world.
    near_xy, radius_m
        Build only the rocks whose footprint comes within ``radius_m`` of ``near_xy`` (all rocks
        when either is ``None``).

    Returns
    -------
    tuple
        The model and, per geom id, the index into ``truth.rocks`` (``-1`` for the terrain).
    """
    spec = mujoco.MjSpec()
    spec.modelname = "ground_truth_rays"
    verts = np.asarray(truth.height_m, dtype=float)
    zmin = float(verts.min())
    zrange = max(float(verts.max()) - zmin, 1e-6)
    wx, wy = truth.size_m
    hf = spec.add_hfield(name="terrain", nrow=verts.shape[0], ncol=verts.shape[1],
                         size=[wx / 2, wy / 2, zrange, 1.0])
    norm = (verts - zmin) / zrange
    hf.userdata = norm.ravel().astype(np.float32).tolist()
    spec.worldbody.add_geom(name="terrain", type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="terrain",
                            pos=[wx / 2, wy / 2, zmin])
    rk = truth.rocks
    idx = np.arange(len(rk))
    if near_xy is not None and radius_m is not None and len(rk):
        p = np.asarray(near_xy, dtype=float).reshape(2)
        idx = idx[np.hypot(rk.x_m - p[0], rk.y_m - p[1]) <= radius_m + rk.diameter_m / 2]
    for i in idx:
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_ELLIPSOID, group=ROCK_GROUP,
                                size=[rk.diameter_m[i] / 2, rk.diameter_m[i] / 2, rk.height_m[i]],
                                pos=[rk.x_m[i], rk.y_m[i], rk.z_m[i]])
    model = spec.compile()
    # float32 storage of the normalised heights: the compiled heights differ from height_m by ~1e-7 * range.
    rock_of_geom = np.concatenate([[-1], idx]).astype(np.int64)
    return model, rock_of_geom


def mujoco_ray_distances(model: mujoco.MjModel, data: mujoco.MjData, origin: np.ndarray, directions: np.ndarray,
                         cutoff_m: float) -> tuple[np.ndarray, np.ndarray]:
    """``mj_multiRay`` from ``origin`` along unit ``directions``: distances (``-1`` miss) and geom ids."""
    dirs = np.ascontiguousarray(np.asarray(directions, dtype=float).reshape(-1, 3))
    n = dirs.shape[0]
    geomid = np.full(n, -1, dtype=np.int32)
    dist = np.full(n, -1.0)
    mujoco.mj_multiRay(model, data, np.asarray(origin, dtype=float).reshape(3), dirs.ravel(), None, 1, -1,
                       geomid, dist, None, n, float(cutoff_m))
    dist[(dist > cutoff_m)] = -1.0
    return dist, geomid
