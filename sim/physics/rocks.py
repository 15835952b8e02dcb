"""Rocks in the MuJoCo scene: the map's rocks (boxes on obstacle cells) and, in a ground-truth world,
the hidden rocks the map never showed (ellipsoids), each set in its own body with a contact sensor.

Bodies and their rover-contact sensors: ``rocks`` -> ``rock_contact`` (always), and in a rough world
``hazard_rocks`` -> ``hazard_contact`` and ``drivable_rocks`` -> ``drivable_contact``. A hidden
rock is the primitive :mod:`sim.world.rocks` defines (and the range sensor ray-casts): an ellipsoid
with semi-axes ``(D/2, D/2, height)`` centred on the true ground, its lower half buried. Rocks are
built only within a margin of the path (``None``: all); every rock has the terrain's contact
settings.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np
from scipy import ndimage

from planner.grid import cell_to_world

if TYPE_CHECKING:
    from sim.world.truth import GroundTruth

#: Half width of a map rock's box, in cells, and its height above the cell's highest vertex (m).
ROCK_HALF_WIDTH_CELLS = 0.4
ROCK_HEIGHT_M = 0.35
#: Rock body -> name of its rover-contact sensor.
CONTACT_SENSORS = {"rocks": "rock_contact", "hazard_rocks": "hazard_contact", "drivable_rocks": "drivable_contact"}
#: Contact settings of the terrain, shared by the hidden rocks.
GROUND_FRICTION = (0.8, 0.02, 0.01)


def near_path(shape: tuple[int, int], cells: np.ndarray, margin_cells: int | None) -> np.ndarray:
    """Mask of the cells within ``margin_cells`` (Chebyshev) of the path; every cell for ``None``."""
    if margin_cells is None:
        return np.ones(shape, dtype=bool)
    near = np.zeros(shape, dtype=bool)
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    near[cells[:, 0], cells[:, 1]] = True
    if margin_cells > 0:  # (scipy dilates until nothing changes for iterations=0)
        near = ndimage.binary_dilation(near, np.ones((3, 3), dtype=bool), iterations=int(margin_cells))
    return near


def add_map_rocks(spec: mujoco.MjSpec, verts: np.ndarray, rock_cells: np.ndarray, cell_size_m: float,
                  upsample: int, zmin: float) -> None:
    """One box per map rock cell in the body ``rocks`` (sunk 0.1 m, :data:`ROCK_HEIGHT_M` above the
    cell's highest vertex)."""
    rocks = spec.worldbody.add_body(name="rocks")
    sub = upsample
    centres = cell_to_world(rock_cells, cell_size_m).reshape(-1, 2)
    half = ROCK_HALF_WIDTH_CELLS * cell_size_m
    for (r, c), (x, y) in zip(rock_cells, centres, strict=True):
        patch = verts[r * sub : (r + 1) * sub + 1, c * sub : (c + 1) * sub + 1]
        lo, hi = float(patch.min()) - 0.1, float(patch.max()) + ROCK_HEIGHT_M
        rocks.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[float(x), float(y), (lo + hi) / 2],
                       size=[half, half, (hi - lo) / 2], rgba=[0.35, 0.30, 0.28, 1.0])
    _keep_valid(rocks, zmin)


def add_hidden_rocks(spec: mujoco.MjSpec, truth: GroundTruth, near: np.ndarray, zmin: float) -> np.ndarray:
    """The truth's hidden rocks whose centre lies in a ``near`` cell, as ellipsoids in the bodies
    ``hazard_rocks`` and ``drivable_rocks``; returns the indices (into ``truth.rocks``) built."""
    rk = truth.rocks
    s = truth.cell_size_m
    col = np.clip((rk.x_m / s).astype(np.int64), 0, truth.shape[1] - 1)
    row = np.clip((rk.y_m / s).astype(np.int64), 0, truth.shape[0] - 1)
    built = np.flatnonzero(near[row, col]) if len(rk) else np.zeros(0, dtype=np.int64)
    bodies = {True: spec.worldbody.add_body(name="hazard_rocks"),
              False: spec.worldbody.add_body(name="drivable_rocks")}
    for i in built:
        hazard = bool(rk.hazard[i])
        bodies[hazard].add_geom(
            type=mujoco.mjtGeom.mjGEOM_ELLIPSOID, size=[rk.diameter_m[i] / 2, rk.diameter_m[i] / 2, rk.height_m[i]],
            pos=[float(rk.x_m[i]), float(rk.y_m[i]), float(rk.z_m[i])], friction=list(GROUND_FRICTION),
            condim=3, rgba=[0.55, 0.25, 0.2, 1.0] if hazard else [0.45, 0.4, 0.36, 1.0])
    for body in bodies.values():
        _keep_valid(body, zmin)
    return built


def add_contact_sensors(spec: mujoco.MjSpec, bodies: tuple[str, ...]) -> None:
    """One sensor per rock body: whether the rover touches it (found by the contact's body pair)."""
    for body in bodies:
        spec.add_sensor(name=CONTACT_SENSORS[body], type=mujoco.mjtSensor.mjSENS_CONTACT,
                        objtype=mujoco.mjtObj.mjOBJ_XBODY, objname="rover/rover",
                        reftype=mujoco.mjtObj.mjOBJ_BODY, refname=body, intprm=[1, 0, 1])


def _keep_valid(body: mujoco.MjsBody, zmin: float) -> None:
    """A body without geoms would make its contact sensor invalid: give it one that touches nothing."""
    if not body.first_geom():
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01], pos=[-10.0, -10.0, zmin - 10.0],
                      contype=0, conaffinity=0)
