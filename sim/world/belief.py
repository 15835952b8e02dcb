"""The rover's belief map: the orbital map, overwritten cell by cell by what the range sensor saw
(blocked when a step or slope is beyond the rover's limits, else seen free)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from planner.costmap import Costmap
from planner.errors import InputError
from planner.grid import world_to_cell
from planner.scenarios import Scenario
from sim.world.sensing import ScanResult
from sim.world.truth import drivable_step_limit_m

#: Cell status codes of :attr:`BeliefMap.status`.
UNSEEN, SEEN_FREE, SEEN_BLOCKED = 0, 1, 2
#: Hits kept per cell, the most recent (later scans are closer, so denser and more precise): the
#: step estimate compares a cell's hits with its block's, so the cost per cell stays bounded.
MAX_HITS_PER_CELL = 48
#: Ground-plane refits of a cell's 3 x 3 block to the hits within half a step limit of the plane.
PLANE_REFITS = 3
#: Quantile of the block's hits (about the orbital tilt) that starts the ground plane.
GROUND_QUANTILE = 0.1


@numba.njit(cache=True)
def _local_step(own_xy: np.ndarray, own_z: np.ndarray, xy: np.ndarray, z: np.ndarray, window_m: float) -> float:
    """Largest ``z_p - z_q`` over own hits ``p`` and hits ``q`` within ``window_m`` horizontally.

    Only a cell's own hits count as the top of a step: the ground next to a rock in the neighbour
    cell is not a step of this cell.
    """
    best = 0.0
    w2 = window_m * window_m
    for i in range(own_xy.shape[0]):
        for j in range(xy.shape[0]):
            dx = xy[j, 0] - own_xy[i, 0]
            dy = xy[j, 1] - own_xy[i, 1]
            if dx * dx + dy * dy <= w2:
                d = own_z[i] - z[j]
                if d > best:
                    best = d
    return best


@dataclass(frozen=True, eq=False)
class BeliefUpdate:
    """Cells ``(n, 2)`` whose belief changed in one :meth:`BeliefMap.integrate`.

    Attributes
    ----------
    newly_blocked, newly_freed
        Cells that became blocked / became free (a replanner's cost changes).
    newly_seen
        Cells seen for the first time.
    updated
        Every cell whose elevation, slope or step was re-estimated.
    """

    newly_blocked: np.ndarray
    newly_freed: np.ndarray
    newly_seen: np.ndarray
    updated: np.ndarray

    @property
    def changed(self) -> bool:
        """Whether any cell changed between blocked and free."""
        return bool(len(self.newly_blocked) or len(self.newly_freed))


class BeliefMap:
    """What the rover believes about the ground, per planner cell (see the module docstring).

    Parameters
    ----------
    costmap
        The orbital map the belief starts from.
    step_limit_m
        Drivable step limit (``sim.world.truth.drivable_step_limit_m``).
    max_slope_deg
        Slope limit (default: the costmap's; ``None`` checks no slope).
    min_hits
        Hits a cell needs to count as seen.
    step_window_m
        Horizontal distance over which a height difference counts as a step (default 0.3 m, about
        the wheel's diameter).

    Attributes
    ----------
    elevation_m, slope_deg, step_m
        ``(H, W)`` belief layers (``step_m`` is NaN where unseen).
    blocked, seen
        ``(H, W)`` masks.
    """

    def __init__(self, costmap: Costmap, step_limit_m: float, max_slope_deg: float | None = None,
                 min_hits: int = 3, step_window_m: float = 0.3) -> None:
        if not step_limit_m > 0:
            raise InputError(f"step limit must be positive, got {step_limit_m}")
        if min_hits < 1:
            raise InputError(f"min_hits must be >= 1, got {min_hits}")
        self.cell_size_m = costmap.cell_size_m
        self.shape = costmap.shape
        self.step_limit_m = float(step_limit_m)
        self.max_slope_deg = max_slope_deg if max_slope_deg is not None else costmap.max_slope_deg
        self.min_hits = int(min_hits)
        if not step_window_m > 0:
            raise InputError(f"step window must be positive, got {step_window_m}")
        self.step_window_m = float(step_window_m)
        self.map_obstacle = np.array(costmap.obstacle, dtype=bool)
        self.elevation_m = np.array(costmap.elevation_m, dtype=float)
        self.slope_deg = np.array(costmap.slope_deg, dtype=float)
        if min(self.shape) >= 2:
            self._orbital_gy, self._orbital_gx = np.gradient(self.elevation_m, self.cell_size_m)
        else:
            self._orbital_gy = self._orbital_gx = np.zeros(self.shape)
        self.step_m = np.full(self.shape, np.nan)
        self.blocked = ~np.array(costmap.passable, dtype=bool)
        self.seen = np.zeros(self.shape, dtype=bool)
        self._points: dict[int, np.ndarray] = {}

    @classmethod
    def from_scenario(cls, scenario: Scenario, step_limit_m: float | None = None, **kwargs: object) -> BeliefMap:
        """Belief from a scenario's orbital map; the step limit defaults to the rover's."""
        limit = step_limit_m if step_limit_m is not None else drivable_step_limit_m(scenario.rover)
        return cls(scenario.costmap, limit, **kwargs)  # type: ignore[arg-type]

    @property
    def passable(self) -> np.ndarray:
        """Cells the planner may use under the current belief."""
        return ~self.blocked

    @property
    def status(self) -> np.ndarray:
        """``(H, W)`` ``UNSEEN`` / ``SEEN_FREE`` / ``SEEN_BLOCKED`` codes."""
        out = np.full(self.shape, UNSEEN, dtype=np.int8)
        out[self.seen & ~self.blocked] = SEEN_FREE
        out[self.seen & self.blocked] = SEEN_BLOCKED
        return out

    def hits_in(self, cell: tuple[int, int]) -> np.ndarray:
        """``(m, 3)`` hits stored for a cell."""
        return self._points.get(int(cell[0]) * self.shape[1] + int(cell[1]), np.zeros((0, 3)))

    def integrate(self, result: ScanResult) -> BeliefUpdate:
        """Add a scan's hits and re-estimate the cells they fall in."""
        h, w = self.shape
        s = self.cell_size_m
        pts = np.asarray(result.points)[np.asarray(result.hit)]
        cells = world_to_cell(pts[:, :2], s) if len(pts) else np.zeros((0, 2), dtype=np.int64)
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)
        pts, cells = pts[inside], cells[inside]
        flat = cells[:, 0] * w + cells[:, 1]
        order = np.argsort(flat, kind="stable")
        flat, pts = flat[order], pts[order]
        uniq, first = np.unique(flat, return_index=True)
        for f, part in zip(uniq, np.split(pts, first[1:]), strict=True):
            old = self._points.get(int(f))
            merged = part if old is None else np.concatenate([old, part])
            self._points[int(f)] = merged[-MAX_HITS_PER_CELL:].copy()
        # Only the cells with new hits are re-estimated: a neighbour's estimate would move a little with
        # its block, but its own hits decide its step, and re-estimating the 3 x 3 halo cost 9 times more.
        affected = np.zeros(self.shape, dtype=bool)
        affected.flat[uniq] = True
        was_blocked = self.blocked.copy()
        was_seen = self.seen.copy()
        updated = []
        for r, c in np.argwhere(affected):
            own = self._points.get(int(r * w + c))
            if own is None or len(own) < self.min_hits:
                continue
            block = [self._points[int(rr * w + cc)] for rr in range(max(r - 1, 0), min(r + 2, h))
                     for cc in range(max(c - 1, 0), min(c + 2, w)) if int(rr * w + cc) in self._points]
            self._estimate(int(r), int(c), own, np.concatenate(block))
            updated.append((r, c))
        newly_blocked = np.argwhere(self.blocked & ~was_blocked)
        newly_freed = np.argwhere(~self.blocked & was_blocked)
        newly_seen = np.argwhere(self.seen & ~was_seen)
        return BeliefUpdate(newly_blocked=newly_blocked, newly_freed=newly_freed, newly_seen=newly_seen,
                            updated=np.array(updated, dtype=np.int64).reshape(-1, 2))

    def _estimate(self, r: int, c: int, own: np.ndarray, block: np.ndarray) -> None:
        s = self.cell_size_m
        step, slope, elev = _estimate_cell(np.ascontiguousarray(own), np.ascontiguousarray(block), (c + 0.5) * s,
                                           (r + 0.5) * s, float(self._orbital_gx[r, c]),
                                           float(self._orbital_gy[r, c]), self.step_limit_m, self.step_window_m)
        self.seen[r, c] = True
        self.step_m[r, c] = step
        self.slope_deg[r, c] = slope
        self.elevation_m[r, c] = elev
        too_steep = self.max_slope_deg is not None and slope > self.max_slope_deg
        self.blocked[r, c] = bool(self.map_obstacle[r, c] or step > self.step_limit_m or too_steep)


@numba.njit(cache=True)
def _estimate_cell(own: np.ndarray, block: np.ndarray, xc: float, yc: float, gx0: float, gy0: float,
                   step_limit_m: float, window_m: float) -> tuple[float, float, float]:
    """Step (m), slope (deg) and ground elevation (m) of a cell from its hits and its 3 x 3 block's.

    Ground plane: start from the orbital tilt through the block's low hits (quantile
    :data:`GROUND_QUANTILE`), then refit (least squares, :data:`PLANE_REFITS` times) to the hits
    within half a step limit of the plane: rocks stand above it and are left out. The step is the
    larger of the cell's tallest hit above its neighbours within ``window_m`` and its tallest hit
    above the plane; the elevation is the median of the cell's detrended hits.
    """
    n = block.shape[0]
    dx = block[:, 0] - xc
    dy = block[:, 1] - yc
    c0, gx, gy = 0.0, gx0, gy0
    c0 = np.quantile(block[:, 2] - gx * dx - gy * dy, GROUND_QUANTILE)
    for _ in range(PLANE_REFITS):
        ata = np.zeros((3, 3))
        atb = np.zeros(3)
        kept = 0
        for i in range(n):
            if abs(block[i, 2] - (c0 + gx * dx[i] + gy * dy[i])) < 0.5 * step_limit_m:
                row = (1.0, dx[i], dy[i])
                for a in range(3):
                    atb[a] += row[a] * block[i, 2]
                    for b in range(3):
                        ata[a, b] += row[a] * row[b]
                kept += 1
        if kept < 3 or abs(np.linalg.det(ata)) < 1e-12 * max(1.0, ata[1, 1] * ata[2, 2]):
            break
        sol = np.linalg.solve(ata, atb)
        c0, gx, gy = sol[0], sol[1], sol[2]
    slope = math.degrees(math.atan(math.hypot(gx, gy)))
    detrended = own[:, 2] - gx * (own[:, 0] - xc) - gy * (own[:, 1] - yc)
    block_z = block[:, 2] - gx * dx - gy * dy
    local = _local_step(own[:, :2].copy(), detrended, block[:, :2].copy(), block_z, window_m)
    step = max(local, detrended.max() - c0)
    return step, slope, float(np.median(detrended))
