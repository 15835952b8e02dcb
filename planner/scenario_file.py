"""``.toml`` scenario files: one source (a generator, a map or a DEM) and the common keys; see
:mod:`planner.scenarios` for the format. Every problem is a one-line ``InputError``."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from planner.dem import load_dem
from planner.errors import InputError
from planner.grid import check_cell
from planner.mapfile import load_npz
from planner.rover import EARTH_GRAVITY_MPS2, MARS_GRAVITY_MPS2, RoverParams
from planner.scenarios import (
    DEFAULT_SUN_ELEVATION_DEG,
    MARS_RELIEF_M,
    MARS_SHAPE,
    PAPER_SIM_RELIEF_M,
    PAPER_SIM_SHAPE,
    Scenario,
    _rng,
    from_arrays,
    mars,
    paper_sim,
)
from planner.sun import Sun
from planner.terrain import random_obstacles
from planner.tomlfile import read_toml


class _Spec:
    """Typed access to a parsed scenario file: every wrong type is a one-line ``InputError``."""

    def __init__(self, path: Path, data: dict[str, Any]) -> None:
        self.path = path
        self.data = data

    def _bad(self, key: str, what: str) -> InputError:
        return InputError(f"scenario file {self.path}: '{key}' must be {what}, got {self.data[key]!r}")

    def __contains__(self, key: str) -> bool:
        return key in self.data

    def number(self, key: str, default: float) -> float:
        if key not in self.data:
            return default
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self._bad(key, "a finite number")
        return float(v)

    def integer(self, key: str, default: int) -> int:
        if key not in self.data:
            return default
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self._bad(key, "an integer")
        return int(v)

    def flag(self, key: str, default: bool) -> bool:
        if key not in self.data:
            return default
        if not isinstance(self.data[key], bool):
            raise self._bad(key, "true or false")
        return bool(self.data[key])

    def text(self, key: str, default: str | None = None) -> str | None:
        if key not in self.data:
            return default
        if not isinstance(self.data[key], str):
            raise self._bad(key, "a string")
        return str(self.data[key])

    def cell(self, key: str) -> tuple[int, int] | None:
        if key not in self.data:
            return None
        v = self.data[key]
        if (not isinstance(v, list) or len(v) != 2
                or not all(isinstance(x, int) and not isinstance(x, bool) for x in v)):
            raise self._bad(key, "[row, col] with two integers")
        return (int(v[0]), int(v[1]))

    def table(self, key: str, known: set[str] | None = None) -> dict[str, Any]:
        if key not in self.data:
            return {}
        v = self.data[key]
        if not isinstance(v, dict):
            raise self._bad(key, "a table")
        if known is not None and set(v) - known:
            raise InputError(f"scenario file {self.path}: unknown key(s) in [{key}]: "
                             f"{', '.join(sorted(set(v) - known))}")
        return dict(v)


#: Keys that only some sources take, and the sources that take them.
SOURCE_KEYS: dict[str, tuple[str, ...]] = {
    "index": ("paper-sim",),
    "rows": ("mars",),
    "cols": ("mars",),
    "relief_m": ("mars", "paper-sim"),
    "cell_size_m": ("mars", "map", "dem"),
    "slope_limit": ("map", "dem"),
    "window": ("dem",),
    "obstacle_fraction": ("mars", "paper-sim", "map", "dem"),
}

#: Why a key does not apply to a source, where more can be said than that.
_SOURCE_NOTES = {
    "paper-sim": f"its grid is fixed at {PAPER_SIM_SHAPE[0]}x{PAPER_SIM_SHAPE[1]} cells of 1 m; "
                 "use generator 'mars' or a map for another size",
    "mars": "it always applies the rover's slope limit",
}


def _dem_options(spec: _Spec) -> tuple[str, tuple[int, int, int, int] | None, float | None]:
    """Path, window and cell size of the scenario's DEM (``dem = "file"`` or a ``[dem]`` table)."""
    path = spec.path
    value = spec.data["dem"]
    if isinstance(value, str):
        table: dict[str, Any] = {"path": value}
    elif isinstance(value, dict):
        table = spec.table("dem", known={"path", "window", "cell_size_m"})
        if "path" not in table:
            raise InputError(f"scenario file {path}: [dem] needs a 'path'")
    else:
        raise InputError(f"scenario file {path}: 'dem' must be a file name or a [dem] table, got {value!r}")
    for key in ("window", "cell_size_m"):
        if key in table and key in spec:
            raise InputError(f"scenario file {path}: '{key}' is given both at the top level and in [dem]")
        if key in spec:
            table[key] = spec.data[key]
    dem = _Spec(path, table)
    file = dem.text("path")
    window = table.get("window")
    if window is not None and (not isinstance(window, list) or len(window) != 4 or not all(
            isinstance(v, int) and not isinstance(v, bool) for v in window)):
        raise InputError(f"scenario file {path}: 'window' must be [row0, col0, rows, cols] with four integers, "
                         f"got {window!r}")
    cell = dem.number("cell_size_m", math.nan)
    return str(file), (tuple(window) if window is not None else None), (None if math.isnan(cell) else cell)


#: Keys of the ``[world]`` table: the simulator's ground truth (the planner only carries them).
WORLD_KEYS = ("model", "seed", "dem_error_rms_m", "dem_error_corr_m", "roughness_rms_m", "rock_k",
              "min_rock_diameter_m")


def load_toml_scenario(path: Path, seed: int | None, sun_override: Sun | None,
               start: tuple[int, int] | None, goal: tuple[int, int] | None) -> Scenario:
    raw = read_toml(path, "scenario file")
    known = {"name", "map", "generator", "seed", "sun", "rover", "gravity_mps2", "start", "goal",
             "dem", "world"} | set(SOURCE_KEYS)
    unknown = sorted(set(raw) - known)
    if unknown:
        raise InputError(f"scenario file {path}: unknown key(s) {', '.join(unknown)}")
    spec = _Spec(path, raw)
    gen = spec.text("generator")
    sources = [k for k in ("generator", "map", "dem") if k in spec]
    if len(sources) > 1:
        raise InputError(f"scenario file {path}: give one of 'map', 'dem' or 'generator', not "
                         f"{' and '.join(repr(k) for k in sources)}")
    if gen is not None and gen not in ("mars", "paper-sim"):
        raise InputError(f"scenario file {path}: unknown generator {gen!r} (mars, paper-sim)")
    if not sources:
        raise InputError(f"scenario file {path} names neither a 'map', a 'dem' nor a 'generator'")
    source = gen if gen is not None else sources[0]
    for key, takers in SOURCE_KEYS.items():
        if key in spec and source not in takers:
            what = f"generator '{gen}'" if gen is not None else f"a '{source}' scenario"
            note = _SOURCE_NOTES.get(source, "") if key in ("rows", "cols", "cell_size_m", "slope_limit") else ""
            raise InputError(f"scenario file {path}: '{key}' does not apply to {what}"
                             + (f" ({note})" if note else ""))
    gravity = spec.number("gravity_mps2", MARS_GRAVITY_MPS2 if gen == "mars" else EARTH_GRAVITY_MPS2)
    rover_table = spec.table("rover")
    for key, value in rover_table.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InputError(f"scenario file {path}: [rover] {key} must be a number, got {value!r}")
    rover = RoverParams.from_mapping(rover_table, base=RoverParams.default(gravity))
    sun = sun_override
    if sun is None and "sun" in spec:
        sun_spec = _Spec(path, spec.table("sun", known={"azimuth_deg", "elevation_deg"}))
        sun = Sun(sun_spec.number("azimuth_deg", 70.0),
                  sun_spec.number("elevation_deg", DEFAULT_SUN_ELEVATION_DEG))
    the_seed = seed if seed is not None else spec.integer("seed", 0)
    _rng(the_seed)  # a negative seed is bad input even where no rocks are drawn
    name = spec.text("name", path.stem) or path.stem
    start = start if start is not None else spec.cell("start")
    goal = goal if goal is not None else spec.cell("goal")
    nodata_cells = 0
    if gen == "mars":
        sc = mars(seed=the_seed, sun=sun, rover=rover,
                  shape=(spec.integer("rows", MARS_SHAPE[0]), spec.integer("cols", MARS_SHAPE[1])),
                  cell_size_m=spec.number("cell_size_m", 1.0),
                  relief_m=spec.number("relief_m", MARS_RELIEF_M),
                  obstacle_fraction=spec.number("obstacle_fraction", 0.3),
                  gravity_mps2=gravity, start=start, goal=goal)
    elif gen == "paper-sim":
        sc = paper_sim(spec.integer("index", 0), seed=the_seed, rover=rover, sun=sun,
                       relief_m=spec.number("relief_m", PAPER_SIM_RELIEF_M),
                       obstacle_fraction=spec.number("obstacle_fraction", 0.2),
                       start=start, goal=goal)
        sc = dataclasses.replace(sc, gravity_mps2=gravity)
    else:
        if source == "dem":
            file, window, cell = _dem_options(spec)
            dem = load_dem(path.parent / file, window=window, cell_size_m=cell)
            data: dict[str, Any] = {"occupancy": dem.nodata.copy(), "elevation": dem.elevation_m,
                                    "cell_size_m": dem.cell_size_m}
            nodata_cells = dem.nodata_cells
            cell_size = dem.cell_size_m
        else:
            data = load_npz(path.parent / str(spec.text("map")))
            cell_size = spec.number("cell_size_m", float(data.get("cell_size_m", 1.0)))
        occ = np.asarray(data["occupancy"]).astype(bool)
        rows, cols = occ.shape
        start = start if start is not None else data.get("start", (0, 0))
        goal = goal if goal is not None else data.get("goal", (rows - 1, cols - 1))
        if source == "dem":
            for label, cell_rc in (("start", start), ("goal", goal)):
                r, c = check_cell(label, cell_rc, occ.shape)
                if dem.nodata[r, c]:
                    raise InputError(f"scenario file {path}: {label} ({r}, {c}) is on a DEM cell with no data; "
                                     f"give a '{label}' on known terrain")
        if "obstacle_fraction" in spec:
            check_cell("start", start, occ.shape)
            check_cell("goal", goal, occ.shape)
            extra = random_obstacles(occ.shape, spec.number("obstacle_fraction", 0.0),
                                     _rng(the_seed, 17), start, goal, passable=~occ)
            data["occupancy"] = occ | extra
        sc = from_arrays(
            name, data["occupancy"], data["elevation"], cell_size,
            start=start, goal=goal, rover=rover, sun=sun, gravity_mps2=gravity,
            slope_limit=spec.flag("slope_limit", True), seed=the_seed,
        )
    world = spec.table("world", known=set(WORLD_KEYS)) if "world" in spec else None
    return dataclasses.replace(sc, name=name, nodata_cells=nodata_cells, world=world)
