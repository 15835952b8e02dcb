"""The ground truth the rover drives on, which is not the orbital map the planner gets.

Model ``rough`` (see DESIGN.md section 8): the orbital map's elevation is interpolated onto a fine
vertex grid, then three hidden parts are added, each drawn from its own child of one
``numpy.random.SeedSequence(seed)`` (spawned in the order DEM error, roughness, rocks):

* **DEM error** -- a stationary Gaussian random field with *Gaussian* covariance
  ``C(r) = sigma^2 exp(-r^2 / L^2)`` (``L = dem_error_corr_m``; the autocorrelation is ``e^-1``
  at lag ``L``), made by filtering white noise in the Fourier domain with
  ``exp(-(2 pi f)^2 L^2 / 8)`` (the square root of the field's spectrum) on a grid padded by
  ``3 L`` (no wrap-around), then de-meaned and rescaled to exactly ``dem_error_rms_m``. A Gaussian
  kernel gives a smooth (infinitely differentiable) error, as HiRISE DTM errors are.
* **Roughness** -- a fractal surface with amplitude spectrum ``(f^2 + f0^2)^(-(H + 1) / 2)``
  (Hurst ``H = roughness_hurst``, power law above ``f0 = 1 / roughness_wavelength_m``, flat below:
  the map and its error already carry the long wavelengths), de-meaned and rescaled to exactly
  ``roughness_rms_m``.
* **Rocks** -- Golombek & Rapp (1997): cumulative fractional area of rocks of diameter ``>= D``
  ``F_k(D) = k exp(-q(k) D)``, ``q(k) = 1.79 + 0.152 / k``. The number of rocks per square metre
  with diameters in ``[D, D + dD]`` is ``(-dF/dD) / (pi D^2 / 4) dD``; diameters in
  ``[min_rock_diameter_m, max_rock_diameter_m]`` (the largest rock the map would not show,
  default one cell) are drawn by inverse-transform sampling of that number density (its
  cumulative integral is exact, via the exponential integral ``E1``), their count is Poisson with
  mean density x free area. Rock height above the ground is ``0.5 D`` (``rock_height_ratio``).
  Centres are uniform over free cells (largest rocks placed first); a rock whose footprint would
  overlap a map rock (obstacle cell), the start or goal cell, the map's edge or an earlier rock
  is redrawn up to ``PLACEMENT_TRIES`` times, then dropped (``GroundTruth.rocks_dropped``).

Rock primitive (what the scene should build and what :mod:`sim.world.sensing` ray-casts): an
**ellipsoid** with semi-axes ``(D/2, D/2, height)`` centred on the ground surface at the rock's
``(x, y)``: its upper half stands ``height`` above the ground and its lower half is buried, so the
rock's footprint on level ground is the disc of diameter ``D`` (``buried_m = height``).

Drivable step limit: ``min(wheel radius, chassis clearance)`` where the chassis clearance is the
wheel radius plus the height of the chassis's underside above the axles in ``models/rover.xml``
(0.1 + 0.0 m), so ``min(0.1, 0.1) = 0.1`` m for the default rover: a wheel cannot climb a step
taller than its radius, and a rock taller than the clearance strikes the belly between the wheels.
Rocks taller than the limit are hazards, the others are drivable.

Model ``map``: the ground is the orbital map itself (interpolated), with no error, roughness or
hidden rocks -- the world the simulator built before this module.

Fine grid layout: ``upsample = ceil(cell_size_m / vertex_spacing_m)`` vertices per cell edge,
``(upsample H + 1) x (upsample W + 1)`` vertices on cell corners (and, for an even ``upsample``,
cell centres), vertex ``[i, j]`` at ``x = j * spacing_m``, ``y = i * spacing_m`` (row 0 = south,
the costmap's and MuJoCo's heightfield row order; see :mod:`planner.grid`). It is the same layout
as ``sim.scene.hfield_vertices(elevation, s, upsample)``, so ``height_m`` can be a heightfield.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from planner.errors import InputError
from planner.grid import cell_to_world, check_cell
from planner.rover import RoverParams
from planner.scenarios import Scenario
from sim import rover_model_path
from sim.world.fields import _height_at_many, dem_error_field, orbital_vertices, roughness_field, surface_height
from sim.world.rocks import (
    DRIVABLE,
    HAZARD,
    Rocks,
    _place_rocks,
    cumulative_area_fraction,
    golombek_q,
    hazard_cell_fraction,
    hazard_cells,
    hazard_rocks_per_100m2,
    rock_area_fraction,
    rock_cells,
    rock_number_density,
    sample_rock_diameters,
)

#: The rover model whose chassis clearance bounds the drivable step.
ROVER_XML = rover_model_path()
#: Positions tried for one rock before it is dropped.
PLACEMENT_TRIES = 32
MODELS = ("map", "rough")


def rover_chassis_clearance_m(rover: RoverParams, model_path: Path | str | None = None) -> float:
    """Ground clearance of the chassis: wheel radius + (chassis underside - axle height).

    Read from the rover MJCF: the geom named ``chassis`` (``pos[2] - size[2]``, in the rover body
    frame) and the suspension carriers' ``pos[2]`` (the axles; the wheels sit at their carrier's
    origin).
    """
    path = Path(model_path) if model_path is not None else ROVER_XML
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InputError(f"rover model {path} cannot be read: {exc}") from None
    chassis = root.find(".//geom[@name='chassis']")
    carrier = root.find(".//body[@childclass='suspension']")
    if chassis is None or carrier is None:
        raise InputError(f"rover model {path} has no 'chassis' geom or suspension carrier body")
    pos = [float(v) for v in chassis.get("pos", "0 0 0").split()]
    size = [float(v) for v in chassis.get("size", "0 0 0").split()]
    axle_z = float(carrier.get("pos", "0 0 0").split()[2])
    return rover.wheel_radius_m + (pos[2] - size[2]) - axle_z


def drivable_step_limit_m(rover: RoverParams, model_path: Path | str | None = None) -> float:
    """Tallest step the rover drives over: ``min(wheel radius, chassis clearance)`` (0.1 m)."""
    return min(rover.wheel_radius_m, rover_chassis_clearance_m(rover, model_path))


@dataclass(frozen=True)
class WorldParams:
    """How the ground truth departs from the orbital map.

    Attributes
    ----------
    model
        ``"rough"`` (error + roughness + hidden rocks) or ``"map"`` (the map is the world).
    dem_error_rms_m
        RMS of the orbital DEM's vertical error.
    dem_error_corr_m
        Correlation length ``L`` of that error (Gaussian covariance ``exp(-r^2 / L^2)``).
    roughness_rms_m
        RMS of the fractal small-scale roughness.
    vertex_spacing_m
        Largest allowed spacing of the fine height grid (``<= 0.25`` m); the actual spacing
        divides the cell size.
    rock_k
        Golombek-Rapp rock abundance ``k`` in ``[0, 0.3]`` (0: no hidden rocks).
    min_rock_diameter_m
        Smallest rock drawn.
    max_rock_diameter_m
        Largest hidden rock; ``None`` = one cell (larger rocks would be on the map).
    rock_height_ratio
        Rock height above the ground / diameter.
    roughness_hurst
        Hurst exponent of the roughness spectrum, in (0, 1].
    roughness_wavelength_m
        Wavelength above which the roughness spectrum is flat.
    """

    model: str = "rough"
    dem_error_rms_m: float = 0.25
    dem_error_corr_m: float = 5.0
    roughness_rms_m: float = 0.02
    vertex_spacing_m: float = 0.25
    rock_k: float = 0.02
    min_rock_diameter_m: float = 0.1
    max_rock_diameter_m: float | None = None
    rock_height_ratio: float = 0.5
    roughness_hurst: float = 0.8
    roughness_wavelength_m: float = 1.0

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise InputError(f"world model must be one of {', '.join(MODELS)}, got {self.model!r}")
        for f in fields(self):
            if f.name == "model":
                continue
            v = getattr(self, f.name)
            if v is None and f.name == "max_rock_diameter_m":
                continue
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise InputError(f"world parameter {f.name} must be a finite number, got {v!r}")
        for name in ("dem_error_rms_m", "roughness_rms_m"):
            if getattr(self, name) < 0:
                raise InputError(f"world parameter {name} must be >= 0, got {getattr(self, name)}")
        for name in ("dem_error_corr_m", "min_rock_diameter_m", "rock_height_ratio", "roughness_wavelength_m"):
            if getattr(self, name) <= 0:
                raise InputError(f"world parameter {name} must be positive, got {getattr(self, name)}")
        if not 0 < self.vertex_spacing_m <= 0.25:
            raise InputError(f"world parameter vertex_spacing_m must lie in (0, 0.25], got {self.vertex_spacing_m}")
        if not 0 <= self.rock_k <= 0.3:
            raise InputError(f"world parameter rock_k must lie in [0, 0.3], got {self.rock_k}")
        if self.max_rock_diameter_m is not None and self.max_rock_diameter_m <= self.min_rock_diameter_m:
            raise InputError(
                f"world parameter max_rock_diameter_m ({self.max_rock_diameter_m}) must exceed "
                f"min_rock_diameter_m ({self.min_rock_diameter_m})"
            )
        if not 0 < self.roughness_hurst <= 1:
            raise InputError(f"world parameter roughness_hurst must lie in (0, 1], got {self.roughness_hurst}")

    @classmethod
    def mars(cls, **overrides: object) -> WorldParams:
        """HiRISE-like: DEM error 0.25 m RMS correlated over 5 m, 2 cm roughness, k = 0.02 (the goal of
        ``mars`` stays reachable on 7 of world seeds 0-9 once hazards are known; 0 of 10 at 0.05)."""
        return cls(**{"model": "rough", "dem_error_rms_m": 0.25, "dem_error_corr_m": 5.0,
                      "roughness_rms_m": 0.02, "rock_k": 0.02, **overrides})

    @classmethod
    def paper_sim(cls, **overrides: object) -> WorldParams:
        """Scaled to paper-sim's 1 m relief on 20x18 m: error 0.05 m over 3 m, 1 cm roughness, k = 0.02."""
        return cls(**{"model": "rough", "dem_error_rms_m": 0.05, "dem_error_corr_m": 3.0,
                      "roughness_rms_m": 0.01, "rock_k": 0.02, **overrides})

    @classmethod
    def for_scenario(cls, scenario: Scenario, **overrides: object) -> WorldParams:
        """``paper_sim`` defaults for a ``paper-sim:K`` scenario, ``mars`` for anything else."""
        if scenario.name.startswith("paper-sim"):
            return cls.paper_sim(**overrides)
        return cls.mars(**overrides)


def resolve_world(scenario: Scenario, model: str | None = None, seed: int | None = None
                  ) -> tuple[WorldParams | None, int]:
    """The world a run drives: the scenario's ``[world]`` table under the command line's overrides.

    Parameters
    ----------
    scenario
        Its ``world`` table (from a ``.toml`` scenario file) gives the model, the seed and any
        parameter; the defaults are :meth:`WorldParams.for_scenario`'s.
    model
        ``map`` or ``rough`` (``--world``); default: the table's ``model``, else ``map``.
    seed
        World seed (``--world-seed``); default: the table's ``seed``, else the scenario's seed.

    Returns
    -------
    tuple
        ``(None, seed)`` for the ``map`` world, else the parameters and the seed.
    """
    table = dict(scenario.world or {})
    model = model if model is not None else str(table.pop("model", "map"))
    table.pop("model", None)
    world_seed = seed if seed is not None else table.pop("seed", scenario.seed)
    table.pop("seed", None)
    if isinstance(world_seed, bool) or not isinstance(world_seed, int) or world_seed < 0:
        raise InputError(f"world seed must be a non-negative integer, got {world_seed!r}")
    if model not in MODELS:
        raise InputError(f"world model must be one of {', '.join(MODELS)}, got {model!r}")
    if model == "map":
        return None, int(world_seed)
    return WorldParams.for_scenario(scenario, **table), int(world_seed)


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """The world of one episode (see the module docstring).

    Attributes
    ----------
    params, seed
        How it was drawn.
    shape, cell_size_m
        The planner's grid ``(rows, cols)`` and cell size.
    upsample, spacing_m
        Fine vertices per cell edge and their spacing (``cell_size_m / upsample``).
    height_m
        ``(upsample*rows + 1, upsample*cols + 1)`` ground heights (no rocks), row 0 south.
    orbital_m, dem_error_m, roughness_m
        The three parts of ``height_m`` on the same grid (``height_m = orbital + error + rough``).
    rocks
        Hidden rocks.
    obstacle
        The orbital map's rocks (cells); they stay where the map says.
    start, goal
        Cells kept free of hidden rocks.
    step_limit_m
        Drivable step limit (m): taller rocks are hazards.
    rover_half_width_m
        Half the rover's width, half the track plus half a wheel radius (m): how close to a cell
        centre a hazard rock blocks the cell (:func:`hazard_cells`).
        Drivable step limit ``min(wheel radius, chassis clearance)``.
    rocks_dropped
        Rocks drawn that found no place (see the module docstring).
    free_area_m2
        Area of the cells rocks may be centred in (not an obstacle, start or goal).
    """

    params: WorldParams
    seed: int
    shape: tuple[int, int]
    cell_size_m: float
    upsample: int
    spacing_m: float
    height_m: np.ndarray
    orbital_m: np.ndarray
    dem_error_m: np.ndarray
    roughness_m: np.ndarray
    rocks: Rocks
    obstacle: np.ndarray
    start: tuple[int, int]
    goal: tuple[int, int]
    step_limit_m: float
    rover_half_width_m: float
    rocks_dropped: int
    free_area_m2: float

    def __post_init__(self) -> None:
        for name in ("height_m", "orbital_m", "dem_error_m", "roughness_m", "obstacle"):
            getattr(self, name).setflags(write=False)

    @functools.cached_property
    def max_gradient(self) -> float:
        """Steepest gradient (rise per metre) of any heightfield triangle of ``height_m``."""
        z = self.height_m
        sp = self.spacing_m
        a = (z[:-1, 1:] - z[:-1, :-1]) / sp  # lower triangle: along x on the bottom edge
        b = (z[1:, 1:] - z[:-1, 1:]) / sp  # ... along y on the right edge
        c = (z[1:, :-1] - z[:-1, :-1]) / sp  # upper triangle: along y on the left edge
        e = (z[1:, 1:] - z[1:, :-1]) / sp  # ... along x on the top edge
        return float(max(np.hypot(a, b).max(initial=0.0), np.hypot(e, c).max(initial=0.0)))

    @functools.cached_property
    def max_height_m(self) -> float:
        """Highest vertex of ``height_m``."""
        return float(self.height_m.max())

    @property
    def map_rock_cells(self) -> np.ndarray:
        """``(n, 2)`` cells ``(row, col)`` holding the orbital map's rocks."""
        return np.argwhere(self.obstacle)

    @property
    def size_m(self) -> tuple[float, float]:
        """Extent ``(x, y)`` of the map in metres."""
        return (self.shape[1] * self.cell_size_m, self.shape[0] * self.cell_size_m)

    def with_rocks(self, rocks: np.ndarray | list[tuple[float, float, float, float]]) -> GroundTruth:
        """This world with its hidden rocks replaced by ``rocks``, rows ``(x_m, y_m, diameter_m,
        height_m)``, each standing on the ground (half buried, as drawn rocks are) and a hazard when
        taller than :attr:`step_limit_m` (for experiments and tests that place rocks by hand)."""
        a = np.array(rocks, dtype=float).reshape(-1, 4)
        z = self.height_at(a[:, :2]) if len(a) else np.zeros(0)
        rk = Rocks(x_m=a[:, 0].copy(), y_m=a[:, 1].copy(), z_m=np.asarray(z, dtype=float), diameter_m=a[:, 2].copy(),
                   height_m=a[:, 3].copy(), buried_m=a[:, 3].copy(), hazard=a[:, 3] > self.step_limit_m)
        return dataclasses.replace(self, rocks=rk)

    def height_at(self, xy: np.ndarray, method: str = "bilinear") -> np.ndarray:
        """Ground height (no rocks) at world points ``(..., 2)``, edges clamped.

        ``method="bilinear"`` interpolates the fine grid bilinearly; ``"triangles"`` uses MuJoCo's
        heightfield triangles (each square split along its diagonal from vertex ``[i, j]`` to
        ``[i+1, j+1]``), the surface the physics collides with and the sensor ray-casts.
        """
        if method not in ("bilinear", "triangles"):
            raise InputError(f"height interpolation must be 'bilinear' or 'triangles', got {method!r}")
        xy = np.asarray(xy, dtype=float)
        flat = xy.reshape(-1, 2)
        out = _height_at_many(self.height_m, self.spacing_m, flat[:, 0].copy(), flat[:, 1].copy(),
                              method == "triangles")
        return out.reshape(xy.shape[:-1])


def _seed_sequence(seed: int) -> np.random.SeedSequence:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"world seed must be a non-negative integer, got {seed!r}")
    return np.random.SeedSequence(int(seed))


def build_ground_truth(
    scenario: Scenario, params: WorldParams | None = None, seed: int = 0,
    start: tuple[int, int] | None = None, goal: tuple[int, int] | None = None,
) -> GroundTruth:
    """Draw the ground truth of a scenario.

    Parameters
    ----------
    scenario
        Gives the orbital map (elevation, obstacles, cell size) and the rover.
    params
        World parameters (default ``WorldParams.for_scenario(scenario)``).
    seed
        One seed for all three hidden parts: the same seed gives bit-identical arrays.
    start, goal
        Cells kept free of hidden rocks (default: the scenario's).

    Raises
    ------
    InputError
        For a negative seed or an endpoint outside the map.
    """
    params = params if params is not None else WorldParams.for_scenario(scenario)
    ss_dem, ss_rough, ss_rocks = _seed_sequence(seed).spawn(3)
    cm = scenario.costmap
    shape = cm.shape
    start = check_cell("start", start if start is not None else scenario.start, shape)
    goal = check_cell("goal", goal if goal is not None else scenario.goal, shape)
    s = cm.cell_size_m
    up = max(1, int(math.ceil(s / params.vertex_spacing_m - 1e-9)))
    sp = s / up
    orbital = orbital_vertices(cm.elevation_m, s, up)
    vshape = orbital.shape
    rough_model = params.model == "rough"
    if rough_model:
        err = dem_error_field(np.random.default_rng(ss_dem), vshape, sp, params.dem_error_rms_m,
                              params.dem_error_corr_m)
        rgh = roughness_field(np.random.default_rng(ss_rough), vshape, sp, params.roughness_rms_m,
                              params.roughness_hurst, params.roughness_wavelength_m)
    else:
        err = np.zeros(vshape)
        rgh = np.zeros(vshape)
    height = orbital + err + rgh
    forbidden = np.array(cm.obstacle, dtype=bool)
    forbidden[start] = True
    forbidden[goal] = True
    free_cells = np.argwhere(~forbidden)
    free_area = float(len(free_cells)) * s * s
    limit = drivable_step_limit_m(scenario.rover)
    dmax = params.max_rock_diameter_m if params.max_rock_diameter_m is not None else s
    diam = np.zeros(0)
    dropped = 0
    xy = np.zeros((0, 2))
    if rough_model and params.rock_k > 0 and len(free_cells) and dmax > params.min_rock_diameter_m:
        rng = np.random.default_rng(ss_rocks)
        diam = sample_rock_diameters(rng, params.rock_k, params.min_rock_diameter_m, dmax, free_area)
        n = len(diam)
        pick = rng.integers(0, len(free_cells), size=(n, PLACEMENT_TRIES))
        cand = (cell_to_world(free_cells[pick], s) + (rng.random((n, PLACEMENT_TRIES, 2)) - 0.5) * s)
        chosen = _place_rocks(forbidden, s, diam, np.ascontiguousarray(cand), float(max(dmax, s)))
        ok = chosen >= 0
        dropped = int((~ok).sum())
        xy = cand[np.flatnonzero(ok), chosen[ok]]
        diam = diam[ok]
    zc = _height_at_many(height, sp, xy[:, 0].copy(), xy[:, 1].copy(), False) if len(xy) else np.zeros(0)
    rock_h = params.rock_height_ratio * diam
    rocks = Rocks(x_m=xy[:, 0].copy(), y_m=xy[:, 1].copy(), z_m=zc, diameter_m=diam.copy(), height_m=rock_h,
                  buried_m=rock_h.copy(), hazard=rock_h > limit)
    return GroundTruth(
        params=params, seed=int(seed), shape=shape, cell_size_m=s, upsample=up, spacing_m=sp,
        height_m=height, orbital_m=orbital, dem_error_m=err, roughness_m=rgh, rocks=rocks,
        obstacle=np.array(cm.obstacle, dtype=bool), start=start, goal=goal, step_limit_m=limit,
        rover_half_width_m=0.5 * scenario.rover.track_m + 0.5 * scenario.rover.wheel_radius_m,
        rocks_dropped=dropped, free_area_m2=free_area,
    )


def truth_elevation_cells(truth: GroundTruth) -> np.ndarray:
    """True ground height (no rocks) at every cell centre of the planner's grid, ``(rows, cols)``."""
    rows, cols = truth.shape
    cells = np.stack(np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij"), axis=-1)
    return truth.height_at(cell_to_world(cells, truth.cell_size_m))


__all__ = [
    "DRIVABLE", "HAZARD", "GroundTruth", "resolve_world", "Rocks", "WorldParams", "build_ground_truth",
    "surface_height",
    "cumulative_area_fraction",
    "dem_error_field", "drivable_step_limit_m", "golombek_q", "hazard_cell_fraction", "hazard_cells",
    "hazard_rocks_per_100m2", "orbital_vertices", "rock_area_fraction", "rock_cells", "rock_number_density",
    "rover_chassis_clearance_m", "roughness_field", "sample_rock_diameters", "truth_elevation_cells",
]
