"""The layered grid costmap: a hard obstacle mask kept apart from the soft layers.

Layers (all ``(H, W)`` arrays indexed ``[row, col]``; see :mod:`planner.grid` for the convention):

* ``obstacle`` -- rocks: hard constraint, never traversed;
* ``elevation_m`` -- terrain height of each cell centre, metres;
* ``elevation_norm`` -- elevation min-max normalised to [0, 1] (the paper's ``e(n)``);
* ``slope_deg`` -- terrain slope from the elevation's central-difference gradient, degrees;
* ``normal`` -- ``(H, W, 3)`` unit terrain normal in the world frame;
* ``passable`` -- not an obstacle and, when ``max_slope_deg`` is set, no steeper than it.

The solar layers (one per heading) depend on the rover's panel and the sun, so they live in
:mod:`planner.objectives`.
"""

from __future__ import annotations

import logging
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from planner.errors import InputError

log = logging.getLogger(__name__)

#: Bounds on a costmap's numbers, chosen so that every derived value (slopes, normals, per-move
#: lengths and energies, and their sums over any path) stays finite and printable as JSON:
#: cells from 1 mm to 100 km, heights within 100 km of the datum (Mars' whole relief is ~30 km).
MIN_CELL_SIZE_M = 1e-3
MAX_CELL_SIZE_M = 1e5
MAX_ABS_ELEVATION_M = 1e5

#: Bytes of memory a planning run needs per grid cell (layers, successor table, move tables,
#: search state), measured on a 1000x1000 map and rounded up.
BYTES_PER_CELL = 600


#: How long a reading of the available memory is reused (seconds): reading ``/proc/meminfo`` costs
#: about 50 us, a few percent of a small Pareto search; memory does not change that fast.
MEMORY_READING_S = 1.0
_memory_reading: list[float] = [-1e18, 0.0]  # [monotonic time, bytes]


def available_memory_bytes() -> int:
    """Memory available to this process (``MemAvailable`` on Linux, else physical memory), read at
    most once per :data:`MEMORY_READING_S`."""
    now = time.monotonic()
    if now - _memory_reading[0] < MEMORY_READING_S:
        return int(_memory_reading[1])
    have = int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    have = int(line.split()[1]) * 1024
                    break
    except OSError:
        pass
    _memory_reading[0], _memory_reading[1] = now, float(have)
    return have


def check_grid_size(rows: int, cols: int) -> None:
    """Raise ``InputError`` when a ``rows x cols`` grid cannot be planned in memory."""
    if rows < 1 or cols < 1:
        raise InputError(f"grid must have at least one row and one column, got {rows}x{cols}")
    need = int(rows) * int(cols) * BYTES_PER_CELL
    have = available_memory_bytes()
    if need > have // 2:
        raise InputError(
            f"grid of {rows}x{cols} cells is too large to plan in memory: needs about "
            f"{need / 2**30:.1f} GiB, {have / 2**30:.1f} GiB available"
        )


def check_layer_shapes(occupancy: tuple[int, ...], elevation: tuple[int, ...], where: str = "") -> None:
    """Refuse layer shapes that cannot make a grid: not 2-D, different, or too large for memory.

    Parameters
    ----------
    occupancy, elevation
        The two layers' shapes.
    where
        Prefix of the message naming the source (e.g. ``"map file m.npz: "``).

    Raises
    ------
    InputError
        One line naming the problem.
    """
    for name, shape in (("occupancy", occupancy), ("elevation", elevation)):
        if len(shape) != 2:
            raise InputError(f"{where}{name} must be a 2-D array, got shape {tuple(shape)}")
        check_grid_size(*shape)
    if tuple(occupancy) != tuple(elevation):
        raise InputError(f"{where}occupancy {tuple(occupancy)} and elevation {tuple(elevation)} "
                         "have different shapes")


@dataclass(frozen=True, eq=False)
class Costmap:
    """A grid of square cells with an obstacle mask and terrain layers.

    Parameters
    ----------
    cell_size_m
        Cell edge length in metres, in [``MIN_CELL_SIZE_M``, ``MAX_CELL_SIZE_M``] = [1 mm, 100 km].
    obstacle
        ``(H, W)`` array of booleans or real numbers, nonzero where a rock blocks the cell (NaN
        is refused, not counted as a rock).
    elevation_m
        ``(H, W)`` real terrain heights in metres, finite and within ``MAX_ABS_ELEVATION_M``
        (100 km) of zero.
    max_slope_deg
        Cells steeper than this are impassable; ``None`` sets no limit (the paper had none).
    """

    cell_size_m: float
    obstacle: np.ndarray
    elevation_m: np.ndarray
    max_slope_deg: float | None = None
    elevation_norm: np.ndarray = field(init=False, repr=False)
    slope_deg: np.ndarray = field(init=False, repr=False)
    normal: np.ndarray = field(init=False, repr=False)
    passable: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        cs = self.cell_size_m
        if (isinstance(cs, bool) or not isinstance(cs, int | float | np.integer | np.floating)
                or not math.isfinite(cs) or cs <= 0):
            raise InputError(f"cell size must be a positive number of metres, got {cs!r}")
        if not MIN_CELL_SIZE_M <= cs <= MAX_CELL_SIZE_M:
            raise InputError(f"cell size {float(cs):g} m is outside [{MIN_CELL_SIZE_M:g}, {MAX_CELL_SIZE_M:g}] m")
        obstacle = np.asarray(self.obstacle)
        raw_elevation = np.asarray(self.elevation_m)
        for name, arr in (("obstacle", obstacle), ("elevation", raw_elevation)):
            if arr.dtype.kind not in "biuf":
                raise InputError(f"{name} must hold booleans or real numbers, got dtype {arr.dtype}")
        check_layer_shapes(obstacle.shape, raw_elevation.shape)
        if obstacle.dtype.kind == "f" and np.isnan(obstacle).any():
            r, c = np.argwhere(np.isnan(obstacle))[0]
            raise InputError(f"obstacle has {int(np.isnan(obstacle).sum())} NaN value(s), first at cell ({r}, {c})")
        elevation = raw_elevation.astype(float)
        bad = ~np.isfinite(elevation)
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise InputError(
                f"elevation has {int(bad.sum())} NaN or infinite value(s), first at cell ({r}, {c})"
            )
        far = np.abs(elevation) > MAX_ABS_ELEVATION_M
        if far.any():
            r, c = np.argwhere(far)[0]
            raise InputError(f"elevation {elevation[r, c]:g} m at cell ({r}, {c}) is beyond "
                             f"+-{MAX_ABS_ELEVATION_M:g} m ({int(far.sum())} such cell(s)); heights must be metres")
        if self.max_slope_deg is not None and not (0 < self.max_slope_deg < 90):
            raise InputError(f"slope limit must lie in (0, 90) degrees, got {self.max_slope_deg}")
        obstacle = obstacle.astype(bool)
        lo, hi = float(elevation.min()), float(elevation.max())
        norm = (elevation - lo) / (hi - lo) if hi > lo else np.zeros_like(elevation)
        if min(elevation.shape) >= 2:
            gy, gx = np.gradient(elevation, cs)  # d/drow (y), d/dcol (x)
        else:
            gy = np.zeros_like(elevation)
            gx = np.zeros_like(elevation)
        slope = np.degrees(np.arctan(np.hypot(gx, gy)))
        normal = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
        normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
        passable = ~obstacle
        if self.max_slope_deg is not None:
            passable &= slope <= self.max_slope_deg
        for name, value in (("obstacle", obstacle), ("elevation_m", elevation),
                            ("elevation_norm", norm), ("slope_deg", slope), ("normal", normal),
                            ("passable", passable)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "cell_size_m", float(cs))

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return (int(self.obstacle.shape[0]), int(self.obstacle.shape[1]))

    @property
    def relief_m(self) -> float:
        """Total elevation range in metres."""
        return float(self.elevation_m.max() - self.elevation_m.min())

    def flat(self, cell: tuple[int, int]) -> int:
        """Flat index ``row * W + col`` of a cell."""
        return int(cell[0]) * self.shape[1] + int(cell[1])

    def unflat(self, index: int) -> tuple[int, int]:
        """Cell ``(row, col)`` of a flat index."""
        r, c = divmod(int(index), self.shape[1])
        return (r, c)

    def check_endpoint(self, name: str, cell: tuple[int, int]) -> tuple[int, int]:
        """Validate a start or goal cell: inside the grid, not a rock, not too steep."""
        from planner.grid import check_cell

        r, c = check_cell(name, cell, self.shape)
        if self.obstacle[r, c]:
            raise InputError(f"{name} ({r}, {c}) is on an obstacle")
        if not self.passable[r, c]:
            raise InputError(
                f"{name} ({r}, {c}) has slope {self.slope_deg[r, c]:.1f} deg, steeper than the "
                f"rover's limit of {self.max_slope_deg:.1f} deg"
            )
        return (r, c)
