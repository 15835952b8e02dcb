"""Scenarios: a costmap plus start, goal, rover, sun and gravity.

Built-in scenarios (``load_scenario(spec)``):

* ``mars`` (default) -- 100x100 cells of 1 m, a procedural Mars-like terrain (spectral
  synthesis, Hurst 0.8, plus craters with raised rims; total relief 34.4 m) standing in for the
  paper's HiRISE section, 30 % random rocks, sun azimuth 70 deg, Mars gravity, slope limit = the
  rover's maximum slope. The terrain is fixed (``terrain_seed``); ``seed`` redraws the rocks.
* ``paper-sim:K`` (K = 0..79) -- the paper's 80 environments: 20 columns x 18 rows, 20 % random
  rocks, terrain ``K // 10`` (8 distinct smooth terrains) x layout ``K % 10``, elevation in [0, 1]
  with start and goal at 0, start at the top-left cell ``(0, 0)``, goal at the bottom-right cell
  ``(17, 19)``, no slope limit. For physics the normalised elevation is scaled to ``relief_m``
  (default 1 m) on 1 m cells. The solar criterion is off (the paper's runs had none) but a sun is
  set so that incidence can be measured.
* a path to an ``.npz`` map or a ``.toml`` scenario file (see the README for their formats).

Scenario files (``.toml``) take exactly one source: ``generator = "mars"`` (keys ``rows``,
``cols``, ``cell_size_m``, ``relief_m``, ``obstacle_fraction``), ``generator = "paper-sim"``
(``index``, ``relief_m``, ``obstacle_fraction``; its grid is fixed, so ``rows``, ``cols`` and
``cell_size_m`` are refused), ``map = "file.npz"`` (``cell_size_m`` overrides the file's,
``slope_limit``, ``obstacle_fraction``) or a DEM. Common keys: ``name``, ``seed``, ``start``,
``goal``, ``gravity_mps2``, ``[sun]`` and ``[rover]``. A key that does not apply to the source is
an error, never silently ignored.

A DEM (GeoTIFF, or PDS3 ``.IMG`` as HiRISE DTMs are distributed; needs the ``dem`` extra) is
named by ``dem = "file"`` or by a ``[dem]`` table; paths are relative to the scenario file::

    dem = "DTEEC_002118_1510_003608_1510_A01.IMG"   # the whole raster at its pixel size

    [dem]
    path = "DTEEC_002118_1510_003608_1510_A01.IMG"
    window = [12000, 3000, 400, 600]   # row0, col0, rows, cols in the file's pixels
    cell_size_m = 4.0                  # resample (average) to square 4 m cells

``window`` and ``cell_size_m`` may also be written at the top level next to ``dem = "file"``,
not in both places. ``window`` (file pixel order: row 0 is the first line stored) must lie inside
the raster; it is the only part read. ``cell_size_m`` defaults to the coarser pixel side (1 m x 2 m
pixels give 2 m cells) and may not be finer than it (no upsampling). A north-up raster is flipped
so that grid row 0 is its southern edge (see :mod:`planner.grid`); ``start``/``goal`` are cells of
that grid. Cells with no data (the file's nodata / ``MISSING_CONSTANT``, HiRISE NULL) are unknown:
they become obstacles, their count is logged and kept as ``Scenario.nodata_cells``, and an
endpoint on one is refused. ``slope_limit`` (default true) and ``obstacle_fraction`` apply as for
maps.

Numbers are bounded so that every derived cost stays finite: cell sizes and heights as in
:mod:`planner.costmap` (1 mm to 100 km cells, heights within 100 km), ``relief_m`` up to 100 km,
and a single move may cost at most ``MAX_MOVE_ENERGY_J`` (1e12 J).
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planner.costmap import (
    MAX_ABS_ELEVATION_M,
    MAX_CELL_SIZE_M,
    MIN_CELL_SIZE_M,
    Costmap,
    check_grid_size,
)
from planner.errors import InputError, require_file
from planner.grid import check_cell
from planner.mapfile import load_npz
from planner.rover import EARTH_GRAVITY_MPS2, MARS_GRAVITY_MPS2, RoverParams
from planner.sun import Sun
from planner.terrain import add_craters, flatten_pads, normalise, random_obstacles, spectral_terrain

PAPER_SIM_COUNT = 80
PAPER_SIM_TERRAINS = 8
PAPER_SIM_SHAPE = (18, 20)  # rows x cols: "20x18 cell grids"
PAPER_SIM_RELIEF_M = 1.0
MARS_SHAPE = (100, 100)
MARS_RELIEF_M = 34.4
MARS_TERRAIN_SEED = 2
DEFAULT_SUN_ELEVATION_DEG = 30.0

#: Largest predicted energy of one move (driving the diagonal of a cell up the map's whole relief,
#: or a half-turn), in joules: a bound that keeps every path's sums finite (1e12 J is 280 MWh).
MAX_MOVE_ENERGY_J = 1e12

#: Most craters the ``mars`` generator draws (one per 1000 m^2 of map).
MAX_CRATERS = 100_000


@dataclass(frozen=True, eq=False)
class Scenario:
    """Everything a planner and the simulator need about one planning problem.

    Attributes
    ----------
    name
        Scenario spec as given (``mars``, ``paper-sim:3``, a file path).
    costmap
        The layered grid.
    start, goal
        Cells ``(row, col)``.
    rover
        Rover parameters.
    sun
        The sun, or ``None`` (no solar layers, ``solar`` objective unavailable).
    gravity_mps2
        Gravitational acceleration of the scenario.
    solar_criterion
        Whether the paper's algorithms use the solar layer as a criterion.
    seed
        Seed of the random obstacle layout (and terrain, where generated).
    nodata_cells
        Cells of a DEM with no data (unknown terrain, made obstacles); 0 for other sources.
    world
        The scenario file's ``[world]`` table (keys ``model``, ``seed``, ``dem_error_rms_m``,
        ``dem_error_corr_m``, ``roughness_rms_m``, ``rock_k``, ``min_rock_diameter_m``): the
        ground truth the simulator drives; the planner carries it and never reads it.
    """

    name: str
    costmap: Costmap
    start: tuple[int, int]
    goal: tuple[int, int]
    rover: RoverParams
    sun: Sun | None
    gravity_mps2: float
    solar_criterion: bool
    seed: int
    nodata_cells: int = 0
    world: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", self.costmap.check_endpoint("start", self.start))
        object.__setattr__(self, "goal", self.costmap.check_endpoint("goal", self.goal))
        if not (math.isfinite(self.gravity_mps2) and self.gravity_mps2 > 0):
            raise InputError(f"gravity must be a positive number, got {self.gravity_mps2}")
        check_move_energy(self.costmap, self.rover, self.gravity_mps2)

    def with_endpoints(
        self, start: tuple[int, int] | None = None, goal: tuple[int, int] | None = None
    ) -> Scenario:
        """A copy with another start and/or goal (validated)."""
        return dataclasses.replace(
            self, start=start if start is not None else self.start,
            goal=goal if goal is not None else self.goal,
        )


def check_move_energy(costmap: Costmap, rover: RoverParams, gravity_mps2: float) -> float:
    """The largest predicted energy of one move, refused above :data:`MAX_MOVE_ENERGY_J`.

    The bound covers the wheel work ``m g (crr d + dz)`` of a diagonal move climbing the map's
    whole relief (over the drive efficiency), the braking work regenerated going down, and a
    half-turn's ``turn_energy_j_per_rad * pi``.

    Raises
    ------
    InputError
        Naming the energy and the numbers it comes from.
    """
    d = math.sqrt(2.0) * costmap.cell_size_m
    relief = costmap.relief_m
    weight = rover.mass_kg * gravity_mps2
    drive = weight * (rover.crr * d + relief) / rover.drive_efficiency
    regen = weight * relief * rover.regen_efficiency
    turn = rover.turn_energy_j_per_rad * math.pi
    worst = max(drive, regen, turn)
    if not (math.isfinite(worst) and worst <= MAX_MOVE_ENERGY_J):
        raise InputError(
            f"one move may cost {worst:.3g} J, above the bound of {MAX_MOVE_ENERGY_J:g} J (mass "
            f"{rover.mass_kg:g} kg, gravity {gravity_mps2:g} m/s^2, cell {costmap.cell_size_m:g} m, "
            f"relief {relief:g} m, turn {rover.turn_energy_j_per_rad:g} J/rad)"
        )
    return worst


def _check_relief(relief_m: float) -> None:
    if not (isinstance(relief_m, int | float) and not isinstance(relief_m, bool) and math.isfinite(relief_m)
            and 0 < relief_m <= MAX_ABS_ELEVATION_M):
        raise InputError(f"relief must be a positive number of metres up to {MAX_ABS_ELEVATION_M:g}, "
                         f"got {relief_m!r}")


def _rng(*words: int) -> np.random.Generator:
    for w in words:
        if isinstance(w, bool) or int(w) != w or w < 0:
            raise InputError(f"seed must be a non-negative integer, got {w!r}")
    return np.random.default_rng(np.random.SeedSequence([int(w) for w in words]))


def paper_terrain(index: int, shape: tuple[int, int] = PAPER_SIM_SHAPE) -> np.ndarray:
    """One of the paper-sim terrains: smooth, in [0, 1], 0 at the top-left and bottom-right cells.

    A smooth spectral surface is multiplied by a weight that rises from 0 at the two corners over
    four cells, then renormalised so that its maximum is 1.
    """
    rows, cols = shape
    field = spectral_terrain(shape, hurst=1.0, rng=_rng(7, index))
    yy, xx = np.mgrid[0:rows, 0:cols].astype(float)
    d_start = np.hypot(yy, xx)
    d_goal = np.hypot(yy - (rows - 1), xx - (cols - 1))
    weight = np.minimum(1.0, d_start / 4.0) * np.minimum(1.0, d_goal / 4.0)
    return normalise(field * weight)


def paper_sim(
    index: int, seed: int = 0, rover: RoverParams | None = None, sun: Sun | None = None,
    relief_m: float = PAPER_SIM_RELIEF_M, obstacle_fraction: float = 0.2,
    start: tuple[int, int] | None = None, goal: tuple[int, int] | None = None,
) -> Scenario:
    """The paper's simulation environment ``index`` (0..79); see the module docstring.

    ``start`` and ``goal`` default to the paper's corners; the rocks are drawn for the endpoints
    given (never on them, redrawn until they are connected).
    """
    if not 0 <= index < PAPER_SIM_COUNT:
        raise _paper_sim_index_error(index)
    _check_relief(relief_m)
    terrain = index // 10
    layout = index % 10
    elev = paper_terrain(terrain) * relief_m
    start = check_cell("start", start if start is not None else (0, 0), PAPER_SIM_SHAPE)
    goal = check_cell("goal", goal if goal is not None else
                      (PAPER_SIM_SHAPE[0] - 1, PAPER_SIM_SHAPE[1] - 1), PAPER_SIM_SHAPE)
    obstacles = random_obstacles(PAPER_SIM_SHAPE, obstacle_fraction, _rng(seed, 11, index, layout),
                                 start, goal)
    costmap = Costmap(1.0, obstacles, elev, max_slope_deg=None)
    return Scenario(
        name=f"paper-sim:{index}", costmap=costmap, start=start, goal=goal,
        rover=rover or RoverParams.default(EARTH_GRAVITY_MPS2),
        sun=sun or Sun(70.0, DEFAULT_SUN_ELEVATION_DEG), gravity_mps2=EARTH_GRAVITY_MPS2,
        solar_criterion=False, seed=seed,
    )


def mars_terrain(
    shape: tuple[int, int] = MARS_SHAPE, cell_size_m: float = 1.0,
    relief_m: float = MARS_RELIEF_M, terrain_seed: int = MARS_TERRAIN_SEED,
) -> np.ndarray:
    """Procedural Mars-like terrain in metres with total relief ``relief_m`` (min 0).

    A regional tilt rising from the start corner to the goal corner carries 60 % of the relief
    (layered bedrock on a basin flank), a spectral surface (Hurst 0.8, wavelengths below ~8 m
    rolled off) carries the rest, and craters with raised rims (one per 1000 m^2, 4-16 m across)
    are cut into it; the start and goal sit on level pads six cells across. A pure power-law
    surface with 34.4 m of relief over 100 m has a median slope above 25 deg at 1 m cells, which
    no rover drives; this mix has a median slope near 16 deg.
    """
    check_grid_size(*shape)
    rows, cols = shape
    rng = _rng(terrain_seed, 3)
    yy, xx = np.mgrid[0:rows, 0:cols].astype(float)
    tilt = (yy + xx) / max(rows + cols - 2, 1)
    base = spectral_terrain(shape, hurst=0.8, rng=rng, cutoff_cells=8.0 / cell_size_m)
    elev = (0.6 * tilt + 0.24 * base) * relief_m
    count = max(1, int(round(rows * cols * cell_size_m**2 / 1000.0)))
    elev = add_craters(elev, cell_size_m, rng, count, diameter_range_m=(4.0, 16.0))
    elev = flatten_pads(elev, [(0, 0), (rows - 1, cols - 1)], radius_cells=6.0 / cell_size_m)
    return normalise(elev) * relief_m


def mars(
    seed: int = 0, sun: Sun | None = None, rover: RoverParams | None = None,
    shape: tuple[int, int] = MARS_SHAPE, cell_size_m: float = 1.0, relief_m: float = MARS_RELIEF_M,
    obstacle_fraction: float = 0.3, terrain_seed: int = MARS_TERRAIN_SEED,
    gravity_mps2: float = MARS_GRAVITY_MPS2,
    start: tuple[int, int] | None = None, goal: tuple[int, int] | None = None,
) -> Scenario:
    """The Mars case study; see the module docstring.

    ``start`` and ``goal`` default to the corners; the rocks are drawn for the endpoints given.
    """
    if not (math.isfinite(cell_size_m) and cell_size_m > 0):
        raise InputError(f"cell size must be a positive number of metres, got {cell_size_m!r}")
    if not MIN_CELL_SIZE_M <= cell_size_m <= MAX_CELL_SIZE_M:
        raise InputError(f"cell size {cell_size_m:g} m is outside [{MIN_CELL_SIZE_M:g}, {MAX_CELL_SIZE_M:g}] m")
    _check_relief(relief_m)
    if not (math.isfinite(gravity_mps2) and gravity_mps2 > 0):
        raise InputError(f"gravity must be a positive number, got {gravity_mps2}")
    check_grid_size(*shape)
    craters = shape[0] * shape[1] * cell_size_m**2 / 1000.0
    if craters > MAX_CRATERS:
        raise InputError(f"mars generator: {shape[0]}x{shape[1]} cells of {cell_size_m:g} m would need "
                         f"{craters:.3g} craters (one per 1000 m^2), more than {MAX_CRATERS}")
    rover = rover or RoverParams.default(gravity_mps2)
    start = check_cell("start", start if start is not None else (0, 0), shape)
    goal = check_cell("goal", goal if goal is not None else (shape[0] - 1, shape[1] - 1), shape)
    elev = mars_terrain(shape, cell_size_m, relief_m, terrain_seed)
    slope_only = Costmap(cell_size_m, np.zeros(shape, dtype=bool), elev, rover.max_slope_deg)
    obstacles = random_obstacles(shape, obstacle_fraction, _rng(seed, 13), start, goal,
                                 passable=slope_only.passable)
    costmap = Costmap(cell_size_m, obstacles, elev, max_slope_deg=rover.max_slope_deg)
    return Scenario(
        name="mars", costmap=costmap, start=start, goal=goal, rover=rover,
        sun=sun or Sun(70.0, DEFAULT_SUN_ELEVATION_DEG), gravity_mps2=gravity_mps2,
        solar_criterion=True, seed=seed,
    )


def from_arrays(
    name: str, occupancy: np.ndarray, elevation: np.ndarray, cell_size_m: float = 1.0,
    start: tuple[int, int] | None = None, goal: tuple[int, int] | None = None,
    rover: RoverParams | None = None, sun: Sun | None = None,
    gravity_mps2: float = EARTH_GRAVITY_MPS2, slope_limit: bool = True, seed: int = 0,
) -> Scenario:
    """A scenario from arrays (defaults: top-left start, bottom-right goal, Earth gravity)."""
    rover = rover or RoverParams.default(gravity_mps2)
    occupancy = np.asarray(occupancy)
    costmap = Costmap(cell_size_m, occupancy, elevation,
                      max_slope_deg=rover.max_slope_deg if slope_limit else None)
    rows, cols = costmap.shape
    return Scenario(
        name=name, costmap=costmap, start=start if start is not None else (0, 0),
        goal=goal if goal is not None else (rows - 1, cols - 1), rover=rover, sun=sun,
        gravity_mps2=gravity_mps2, solar_criterion=sun is not None, seed=seed,
    )


def paper_sim_index(spec: str) -> int | None:
    """``K`` of a ``paper-sim:K`` spec, or ``None`` for any other spec (not checked against the range)."""
    m = re.fullmatch(r"paper-sim:(\d+)", spec)
    return None if m is None else int(m.group(1))


def builtin_scenario(spec: str) -> bool:
    """Whether ``spec`` names a built-in scenario (``mars``, ``paper-sim:K``), checked without
    building it: ``InputError`` for a ``paper-sim`` index out of range, ``False`` for anything else
    (a file, or an unknown name, which only :func:`load_scenario` can judge)."""
    k = paper_sim_index(spec)
    if k is not None and not k < PAPER_SIM_COUNT:
        raise _paper_sim_index_error(k)
    return spec == "mars" or k is not None


def _paper_sim_index_error(index: int) -> InputError:
    return InputError(f"paper-sim index must lie in 0..{PAPER_SIM_COUNT - 1}, got {index}")


def load_scenario(
    spec: str = "mars", seed: int | None = None, sun_azimuth_deg: float | None = None,
    sun_elevation_deg: float | None = None, rover: RoverParams | None = None,
    start: tuple[int, int] | None = None, goal: tuple[int, int] | None = None,
) -> Scenario:
    """Build a scenario from its command-line spec.

    Parameters
    ----------
    spec
        ``mars``, ``paper-sim:K``, or a path to an ``.npz`` map or a ``.toml`` scenario file.
    seed
        Obstacle-layout seed (default: the scenario's own, 0 for built-ins).
    sun_azimuth_deg, sun_elevation_deg
        Override the sun (a map without a sun gains one).
    rover
        Override the rover parameters.
    start, goal
        Override the endpoints; generated rock layouts are drawn (and redrawn until connected)
        for them.

    Raises
    ------
    InputError
        For an unknown scenario or any invalid input.
    """
    sun: Sun | None = None
    if sun_azimuth_deg is not None or sun_elevation_deg is not None:
        sun = Sun(70.0 if sun_azimuth_deg is None else float(sun_azimuth_deg),
                  DEFAULT_SUN_ELEVATION_DEG if sun_elevation_deg is None else float(sun_elevation_deg))
    s = 0 if seed is None else seed
    _rng(s)  # a negative or fractional seed is bad input
    if spec == "mars":
        return mars(seed=s, sun=sun, rover=rover, start=start, goal=goal)
    k = paper_sim_index(spec)
    if k is not None:
        return paper_sim(k, seed=s, rover=rover, sun=sun, start=start, goal=goal)
    path = Path(spec)
    if path.suffix == ".npz":
        data = load_npz(path)
        sc = from_arrays(str(spec), data["occupancy"], data["elevation"],
                         float(data.get("cell_size_m", 1.0)),
                         start if start is not None else data.get("start"),
                         goal if goal is not None else data.get("goal"),
                         rover=rover, sun=sun, seed=s)
        return sc
    if path.suffix == ".toml":
        require_file(path, "scenario file")
        from planner.scenario_file import load_toml_scenario

        sc = load_toml_scenario(path, seed, sun, start, goal)
        if rover is not None:
            sc = dataclasses.replace(sc, rover=rover)
        return sc
    raise InputError(
        f"unknown scenario {spec!r}: use 'mars', 'paper-sim:K' (K = 0..{PAPER_SIM_COUNT - 1}), "
        "or a path to a .npz map or .toml scenario file"
    )
