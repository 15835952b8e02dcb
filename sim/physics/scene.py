"""Build the MuJoCo world of one episode from a scenario and a cell path (MjSpec).

* Terrain: one ``hfield`` spanning the whole map ``[0, W s] x [0, H s]``. Its vertices sit on a
  grid ``upsample`` times finer than the cells, so that cell centres and cell corners are both
  vertices; vertex heights interpolate the cell-centred elevation bilinearly (edges clamped), so a
  vertex on a cell centre carries exactly the planner's elevation of that cell. MuJoCo stores the
  data normalised to [0, 1] and scales it by ``size[2]``; row 0 is the -y (south) edge, the same
  order as the costmap (see :mod:`planner.grid`).
* Rocks: one static box per obstacle cell (0.8 cell wide, from below the terrain to 0.35 m above
  the highest corner of the cell), all in one body ``rocks`` so that one contact sensor counts rover
  contacts with any of them. By default only rocks within ``rock_margin_cells`` of the path are
  built (a full 100x100 map with 30 % rocks cost +40 % per step, near-path rocks +10 %).
* Rover: ``models/rover.xml`` (or an override) attached at the start cell, facing the first move.
* Sun: a directional light along the sun direction (visual; the meters use the vector itself).
* Physics options come from the rover file; gravity from the scenario.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from scipy import ndimage

from planner.errors import InputError
from planner.grid import HEADINGS_RAD, cell_to_world
from planner.objectives import path_moves
from planner.rover import RoverParams
from planner.scenarios import Scenario
from sim import rover_model_path
from sim.physics.rocks import add_contact_sensors, add_hidden_rocks, add_map_rocks, near_path

if TYPE_CHECKING:
    from sim.world.truth import GroundTruth

#: Default rover model file: ``models/rover.xml`` of the checkout, or the copy installed with the package.
ROVER_XML = rover_model_path()
#: Names the episode runner needs in a rover model.
WHEELS = ("fl", "fr", "rl", "rr")
REQUIRED_SENSORS = ("position", "orientation", "panel_normal", "velocity", "gyro",
                    *(f"torque_{w}" for w in WHEELS), *(f"omega_{w}" for w in WHEELS))
#: Height of the rover's body origin (the axles) above the terrain when it is dropped at the start.
DROP_CLEARANCE_M = 0.03


def load_rover_spec(path: Path | str | None = None) -> mujoco.MjSpec:
    """Parse and check a rover model file (default ``models/rover.xml``).

    Raises
    ------
    InputError
        If the file is missing, is not valid MJCF, or lacks a body, actuator, site or sensor the
        episode runner needs.
    """
    path = Path(path) if path is not None else ROVER_XML
    if not path.is_file():
        raise InputError(f"rover model {path} does not exist")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        spec.compile()
    except ValueError as exc:
        msg = " ".join(str(exc).split())
        raise InputError(f"rover model {path} is not a valid MuJoCo model: {msg}") from None
    missing = []
    if spec.body("rover") is None:
        missing.append("body 'rover'")
    if spec.site("panel") is None:
        missing.append("site 'panel'")
    names = {a.name for a in spec.actuators}
    missing += [f"actuator 'wheel_{w}'" for w in WHEELS if f"wheel_{w}" not in names]
    snames = {s.name for s in spec.sensors}
    missing += [f"sensor '{s}'" for s in REQUIRED_SENSORS if s not in snames]
    if missing:
        raise InputError(f"rover model {path} lacks {', '.join(missing)}")
    return spec


def check_model_matches(spec: mujoco.MjSpec, rover: RoverParams, path: Path | str | None = None) -> None:
    """Refuse a rover model whose mass differs from the planner's rover (one source of truth).

    The planner predicts energy from ``rover.mass_kg``; a model of another mass would make every
    planned-vs-simulated comparison wrong without a word.
    """
    model = spec.compile()
    mass = float(model.body_subtreemass[model.body("rover").id])
    if not math.isclose(mass, rover.mass_kg, rel_tol=0.01):
        raise InputError(
            f"rover model {path or ROVER_XML} weighs {mass:.2f} kg but the planner's rover has "
            f"{rover.mass_kg:.2f} kg: set mass_kg in the scenario file's [rover] table"
        )


def elevation_at(elevation_m: np.ndarray, cell_size_m: float, xy: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of cell-centred elevation at world points (edges clamped).

    This is the surface the heightfield's vertices sample; at a cell centre it returns the cell's
    elevation exactly.
    """
    xy = np.asarray(xy, dtype=float)
    h, w = elevation_m.shape
    u = np.clip(xy[..., 0] / cell_size_m - 0.5, 0.0, w - 1.0)  # column coordinate
    v = np.clip(xy[..., 1] / cell_size_m - 0.5, 0.0, h - 1.0)  # row coordinate
    return ndimage.map_coordinates(np.asarray(elevation_m, dtype=float),
                                   np.stack([np.ravel(v), np.ravel(u)]), order=1,
                                   mode="nearest").reshape(np.shape(u))


def hfield_vertices(elevation_m: np.ndarray, cell_size_m: float, upsample: int) -> np.ndarray:
    """Heights of the ``(u H + 1) x (u W + 1)`` heightfield vertices (row 0 = south edge)."""
    h, w = elevation_m.shape
    ys = np.arange(upsample * h + 1) * cell_size_m / upsample
    xs = np.arange(upsample * w + 1) * cell_size_m / upsample
    xx, yy = np.meshgrid(xs, ys)
    return elevation_at(elevation_m, cell_size_m, np.stack([xx, yy], axis=-1))


@dataclass(frozen=True, eq=False)
class Scene:
    """A compiled episode world and the indices the episode runner reads.

    Attributes
    ----------
    model
        The compiled MuJoCo model (rover names are prefixed ``rover/``).
    cells
        The planned path, ``(N, 2)`` cells.
    rock_cells
        Obstacle cells that have a rock geom.
    start_xyz, start_yaw_rad
        Where the rover was placed.
    sensor
        Sensor name (without prefix) -> slice into ``data.sensordata``.
    wheel_actuators
        Actuator ids of ``fl, fr, rl, rr``.
    left_wheels, right_wheels
        Indices into ``WHEELS`` of the left (+y) and right wheels.
    sun_direction
        Unit vector towards the sun, or ``None``.
    map_size_m
        Width (x) and height (y) of the map.
    truth
        The ground-truth world driven (``None``: the map is the world).
    hidden_rocks
        Indices into ``truth.rocks`` of the hidden rocks built.
    """

    model: mujoco.MjModel
    cells: np.ndarray
    rock_cells: np.ndarray
    start_xyz: np.ndarray
    start_yaw_rad: float
    sensor: dict[str, slice]
    wheel_actuators: np.ndarray
    left_wheels: tuple[int, ...]
    right_wheels: tuple[int, ...]
    sun_direction: np.ndarray | None
    map_size_m: tuple[float, float]
    truth: GroundTruth | None = None
    hidden_rocks: np.ndarray | None = None

    def drive(self, ctrl: np.ndarray, left_radps: float, right_radps: float) -> None:
        """Set the wheel actuators' velocity targets in ``ctrl`` (``data.ctrl``): skid steering."""
        for i in self.left_wheels:
            ctrl[self.wheel_actuators[i]] = left_radps
        for i in self.right_wheels:
            ctrl[self.wheel_actuators[i]] = right_radps


def build_scene(
    scenario: Scenario,
    cells: np.ndarray,
    model_path: Path | str | None = None,
    rock_margin_cells: int | None = 3,
    upsample: int = 2,
    timestep_s: float | None = None,
    crr: float | None = None,
    rover: RoverParams | None = None,
    truth: GroundTruth | None = None,
    rocks_near: np.ndarray | None = None,
) -> Scene:
    """Build and compile the world of one episode.

    Parameters
    ----------
    scenario
        Costmap, sun and gravity.
    cells
        The planned path (``(N, 2)`` cells, ``N >= 1``); the rover starts on ``cells[0]`` facing the
        first move.
    model_path
        Rover MJCF file (default ``models/rover.xml``).
    rock_margin_cells
        Build rocks only within this many cells of the path; ``None`` builds every rock.
    upsample
        Heightfield vertices per cell edge (>= 1).
    timestep_s
        Physics timestep (default: the rover file's).
    crr
        Rolling-resistance coefficient of the wheel contacts (default: the file's).
    rover
        Parameters giving the wheel radius (default: the scenario's).
    truth
        A ground-truth world to drive instead of the map (:mod:`sim.world.truth`): its fine height
        grid is the heightfield (``upsample`` is then the truth's) and its hidden rocks near the path
        are built (:func:`sim.physics.rocks.add_hidden_rocks`); ``None``: the map is the world.
    rocks_near
        Cells whose surroundings get rocks (default ``cells``; a replanned drive passes every path so far).

    Raises
    ------
    InputError
        For a bad model file or a path that is empty or leaves the map.
    """
    cm = scenario.costmap
    rover = rover or scenario.rover
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(cells) == 0:
        raise InputError("cannot simulate an empty path")
    h, w = cm.shape
    if (cells < 0).any() or (cells[:, 0] >= h).any() or (cells[:, 1] >= w).any():
        raise InputError(f"path leaves the {h}x{w} map")
    if upsample < 1:
        raise InputError(f"heightfield upsampling must be >= 1, got {upsample}")
    s = cm.cell_size_m
    rover_spec = load_rover_spec(model_path)
    spec = _world_spec(rover_spec, scenario, timestep_s)
    if truth is not None:
        verts, upsample = np.asarray(truth.height_m, dtype=float), truth.upsample
    else:
        verts = hfield_vertices(cm.elevation_m, s, upsample)
    zmin, zrange = _add_terrain(spec, verts, (w * s, h * s))
    near = near_path(cm.shape, cells if rocks_near is None else rocks_near, rock_margin_cells)
    rock_cells = np.argwhere(np.asarray(cm.obstacle, dtype=bool) & near)
    add_map_rocks(spec, verts, rock_cells, s, upsample, zmin)
    hidden = add_hidden_rocks(spec, truth, near, zmin) if truth is not None else np.zeros(0, dtype=np.int64)
    sun = _add_sun(spec, scenario, (w * s, h * s), zmin + zrange)
    if truth is not None:
        def ground(xy: np.ndarray) -> np.ndarray:
            return truth.height_at(xy)
    else:
        def ground(xy: np.ndarray) -> np.ndarray:
            return elevation_at(cm.elevation_m, s, xy)
    start_xyz, yaw = _add_rover(spec, rover_spec, scenario, cells, rover, crr, ground)
    add_contact_sensors(spec, ("rocks",) if truth is None else ("rocks", "hazard_rocks", "drivable_rocks"))
    try:
        model = spec.compile()
    except ValueError as exc:
        raise InputError(f"scene does not compile: {' '.join(str(exc).split())}") from None
    sensor, act, left, right = _rover_indices(model)
    return Scene(model=model, cells=cells, rock_cells=rock_cells, start_xyz=start_xyz, start_yaw_rad=yaw,
                 sensor=sensor, wheel_actuators=act, left_wheels=left, right_wheels=right,
                 sun_direction=sun, map_size_m=(w * s, h * s), truth=truth, hidden_rocks=hidden)


def _world_spec(rover_spec: mujoco.MjSpec, scenario: Scenario, timestep_s: float | None) -> mujoco.MjSpec:
    """An empty world with the rover file's solver options, the scenario's gravity and timestep."""
    cm = scenario.costmap
    spec = mujoco.MjSpec()
    spec.modelname = "rover_scene"
    opt = spec.option
    ropt = rover_spec.option
    opt.timestep = float(timestep_s) if timestep_s is not None else ropt.timestep
    opt.integrator, opt.cone, opt.impratio, opt.solver = ropt.integrator, ropt.cone, ropt.impratio, ropt.solver
    opt.gravity = [0.0, 0.0, -float(scenario.gravity_mps2)]
    spec.visual.global_.offwidth = 1280
    spec.stat.extent = max(cm.shape) * cm.cell_size_m
    return spec


def _add_terrain(spec: mujoco.MjSpec, verts: np.ndarray, size_m: tuple[float, float]) -> tuple[float, float]:
    """The heightfield geom ``terrain`` over ``[0, width] x [0, height]``; returns its base and range (m).

    MuJoCo stores heights normalised to [0, 1] and scales them by ``size[2]`` (DESIGN.md §7).
    """
    width_m, height_m = size_m
    zmin = float(verts.min())
    zrange = float(verts.max()) - zmin
    norm = (verts - zmin) / zrange if zrange > 1e-9 else np.zeros_like(verts)
    if zrange <= 1e-9:
        norm[0, 0] = 1.0  # a constant field cannot be normalised; a 1 mm corner keeps it flat
        zrange = 1e-3
    hf = spec.add_hfield(name="terrain", nrow=verts.shape[0], ncol=verts.shape[1],
                         size=[width_m / 2, height_m / 2, zrange, 1.0])
    hf.userdata = norm.ravel().astype(np.float32).tolist()
    spec.worldbody.add_geom(name="terrain", type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="terrain",
                            pos=[width_m / 2, height_m / 2, zmin], rgba=[0.72, 0.45, 0.30, 1.0],
                            friction=[0.8, 0.02, 0.01], condim=3)
    return zmin, zrange


def _add_sun(spec: mujoco.MjSpec, scenario: Scenario, size_m: tuple[float, float], top_m: float) -> np.ndarray | None:
    """A directional light from the sun (straight down without one); returns the sun direction."""
    sun = scenario.sun.direction if scenario.sun is not None else None
    light_dir = -sun if sun is not None and sun[2] > 0 else np.array([0.0, 0.0, -1.0])
    spec.worldbody.add_light(name="sun", type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                             dir=light_dir.tolist(), pos=[size_m[0] / 2, size_m[1] / 2, top_m + 20],
                             diffuse=[0.9, 0.9, 0.9], castshadow=False)
    return sun


def _add_rover(spec: mujoco.MjSpec, rover_spec: mujoco.MjSpec, scenario: Scenario, cells: np.ndarray,
               rover: RoverParams, crr: float | None, ground: Callable[[np.ndarray], np.ndarray],
               ) -> tuple[np.ndarray, float]:
    """Attach the rover at the start, facing the first move, dropped just clear of the ground under
    its wheels (``ground(xy)``: heights at world points). Returns the start position and yaw."""
    cm = scenario.costmap
    s = cm.cell_size_m
    start_xy = cell_to_world(cells[0], s)
    yaw = float(HEADINGS_RAD[path_moves(cells)[0]]) if len(cells) > 1 else 0.0
    # Drop height: clear the highest terrain under the wheels (the start may be on a slope).
    c, sn = math.cos(yaw), math.sin(yaw)
    hx, hy = rover.wheelbase_m / 2, rover.track_m / 2
    wheels_xy = np.array([[start_xy[0] + c * dx - sn * dy, start_xy[1] + sn * dx + c * dy]
                          for dx in (-hx, hx) for dy in (-hy, hy)])
    top = float(np.max(ground(np.vstack([wheels_xy, start_xy]))))
    z0 = top + rover.wheel_radius_m + DROP_CLEARANCE_M
    if crr is not None:
        for g in rover_spec.geoms:
            if g.type == mujoco.mjtGeom.mjGEOM_CYLINDER and g.name.startswith("wheel"):
                g.friction = [g.friction[0], g.friction[1], float(crr) * rover.wheel_radius_m]
    rover_spec.option.timestep = spec.option.timestep  # same options on both sides: no attach conflict
    rover_spec.option.gravity = spec.option.gravity
    frame = spec.worldbody.add_frame(pos=[float(start_xy[0]), float(start_xy[1]), z0],
                                     quat=[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
    spec.attach(rover_spec, prefix="rover/", frame=frame)
    return np.array([start_xy[0], start_xy[1], z0]), yaw


def _rover_indices(model: mujoco.MjModel) -> tuple[dict[str, slice], np.ndarray, tuple[int, ...], tuple[int, ...]]:
    """Sensor slices by name, the wheel actuator ids, and which wheels are left (+y) and right."""
    sensor: dict[str, slice] = {}
    for i in range(model.nsensor):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SENSOR, i).removeprefix("rover/")
        adr = int(model.sensor_adr[i])
        sensor[name] = slice(adr, adr + int(model.sensor_dim[i]))
    act = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"rover/wheel_{wh}")
                    for wh in WHEELS])
    ypos = []  # from the wheels' body positions (y > 0 is left in the body frame)
    for a in act:
        jid = int(model.actuator_trnid[int(a), 0])
        body = int(model.jnt_bodyid[jid])
        ypos.append(float(model.body_pos[int(model.body_parentid[body])][1] + model.body_pos[body][1]))
    left = tuple(i for i, y in enumerate(ypos) if y > 0)
    right = tuple(i for i, y in enumerate(ypos) if y <= 0)
    return sensor, act, left, right
