"""The rover's mast range sensor and the belief map it updates.

Sensor: a body-fixed fan of rays from the top of the mast, ``n_azimuth`` azimuths spread over
``fov_h_deg`` about the heading times ``n_elevation`` elevation rows (a level fan on an uphill
slope sees about a metre of ground; the fan follows the body's attitude, by default a rover resting
on the ground plane, see :func:`scan`). By default the
rows below the horizon are spaced so that on level ground their footprints are evenly spaced in
range between ``min_range_m`` and ``range_m`` (uniform angles would put most hits at the rover's
feet), and two rows look at and above the horizon (0 and +5 deg) to catch rises and tall rocks.

:func:`scan` ray-marches the ground truth in numba against the fine height grid, interpolated
with MuJoCo's heightfield triangles (each square split along the diagonal from vertex ``[i, j]`` to
``[i+1, j+1]``): each step is the ray's height above the ground divided by the fastest the ground
can rise along the ray (the grid's steepest triangle), at least ``march_min_step_m``, so no
crossing longer than that is jumped over; the crossing is refined by bisection. Each rock is
intersected exactly as the ellipsoid :mod:`sim.world.truth` defines (semi-axes
``(D/2, D/2, height)`` centred on the ground). The nearest hit within ``range_m`` wins, so rays see
what MuJoCo collides with (``benchmarks/bench_sensing.py``: distances within 1e-4 m of
``mj_multiRay``). A ray that leaves the map misses.

Belief: :class:`BeliefMap` starts as the orbital map (elevation per cell; blocked = the costmap's
impassable cells: map rocks, and cells steeper than its slope limit where it has one) and bins scan
hits into the planner's cells. A cell with at least ``min_hits`` hits is *seen*. For it a ground
plane is fitted by least squares to the hits of its 3 x 3 block of cells (the slope between
neighbour cells): started from the orbital map's tilt through the block's 10 % lowest hits, then
refitted three times to the hits within half the step limit of the plane, so that rocks do not
tilt it. Its step is the larger of (a) the largest height (residual from that plane) of one of its
own hits above any hit of the block within ``step_window_m`` horizontally (a local max - min at
wheel scale: a cell-wide max - min would add up the terrain's roughness) and (b) the largest
height of its own hits above the plane (the top of a rock too wide for the window). Its elevation
is the median of its hits moved to the cell centre along the plane. A seen cell is *blocked* when
its step exceeds the drivable step limit or its slope exceeds the slope limit, else *seen free*.
Unseen cells keep the orbital values. Occlusion follows from the geometry: a ray ends at its first
hit, so the ground behind a rock gets no hits and is not marked seen. Map rocks stay blocked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from planner.costmap import Costmap
from planner.errors import InputError
from planner.grid import world_to_cell
from planner.scenarios import Scenario
from sim.world.truth import GroundTruth, drivable_step_limit_m, surface_height

#: Cell status codes of :attr:`BeliefMap.status`.
UNSEEN, SEEN_FREE, SEEN_BLOCKED = 0, 1, 2
#: What a ray hit (:attr:`ScanResult.kind`).
MISS, GROUND, ROCK = 0, 1, 2
#: Ground-plane refits of a cell's 3 x 3 block to the hits within half a step limit of the plane.
PLANE_REFITS = 3
#: Quantile of the block's hits (about the orbital tilt) that starts the ground plane.
GROUND_QUANTILE = 0.1


@dataclass(frozen=True)
class RangeSensor:
    """Mast range sensor parameters.

    Attributes
    ----------
    fov_h_deg
        Horizontal field of view, centred on the heading.
    n_azimuth, n_elevation
        Rays across and rows of the fan (``n_azimuth * n_elevation`` rays per scan).
    range_m
        Maximum range.
    mast_height_m
        Sensor height above the ground under the rover.
    rate_hz
        Scans per second (for the caller's loop).
    min_range_m
        Ground range of the lowest row on level ground.
    elevation_deg
        Explicit row elevations (degrees, negative below the horizon); overrides the default rows.
    march_min_step_m
        Smallest ray-march step: a ray can miss only a crossing of the ground shorter than this.
    """

    fov_h_deg: float = 90.0
    n_azimuth: int = 60
    n_elevation: int = 30
    range_m: float = 5.0
    mast_height_m: float = 0.55
    rate_hz: float = 1.0
    min_range_m: float = 0.5
    elevation_deg: tuple[float, ...] | None = None
    march_min_step_m: float = 0.002

    def __post_init__(self) -> None:
        if not 0 < self.fov_h_deg <= 360:
            raise InputError(f"sensor fov_h_deg must lie in (0, 360], got {self.fov_h_deg}")
        if self.n_azimuth < 1 or (self.elevation_deg is None and self.n_elevation < 3):
            raise InputError(f"sensor needs n_azimuth >= 1 and n_elevation >= 3, got {self.n_azimuth}, "
                             f"{self.n_elevation}")
        for name in ("range_m", "mast_height_m", "rate_hz", "min_range_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"sensor {name} must be a positive number, got {v!r}")
        if self.min_range_m >= self.range_m:
            raise InputError(f"sensor min_range_m ({self.min_range_m}) must be below range_m ({self.range_m})")
        if not self.march_min_step_m > 0:
            raise InputError(f"sensor march_min_step_m must be positive, got {self.march_min_step_m}")
        if self.elevation_deg is not None and (len(self.elevation_deg) == 0 or
                                               any(not -90 < e < 90 for e in self.elevation_deg)):
            raise InputError(f"sensor elevation_deg must be angles in (-90, 90), got {self.elevation_deg}")

    @property
    def n_rays(self) -> int:
        """Rays per scan."""
        rows = len(self.elevation_deg) if self.elevation_deg is not None else self.n_elevation
        return self.n_azimuth * rows

    def elevation_angles_rad(self) -> np.ndarray:
        """Row elevations (radians, negative = below the horizon)."""
        if self.elevation_deg is not None:
            return np.radians(np.asarray(self.elevation_deg, dtype=float))
        ground = np.linspace(self.min_range_m, self.range_m, self.n_elevation - 2)
        return np.concatenate([-np.arctan2(self.mast_height_m, ground), np.radians([0.0, 5.0])])

    def directions(self, yaw_rad: float = 0.0, attitude: np.ndarray | None = None) -> np.ndarray:
        """``(n_rays, 3)`` unit ray directions in the world frame (azimuth-major).

        With ``attitude`` (a body-to-world rotation matrix, body x forward, z up) the fan is fixed
        to the body and ``yaw_rad`` is ignored; without it the fan is level about ``yaw_rad``.
        """
        half = math.radians(self.fov_h_deg) / 2
        az = np.linspace(-half, half, self.n_azimuth) if self.n_azimuth > 1 else np.zeros(1)
        el = self.elevation_angles_rad()
        a, e = np.meshgrid(az, el, indexing="ij")
        body = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1).reshape(-1, 3)
        if attitude is None:
            attitude = _yaw_matrix(yaw_rad)
        return body @ np.asarray(attitude, dtype=float).T


def _yaw_matrix(yaw_rad: float) -> np.ndarray:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def terrain_attitude(
    truth: GroundTruth, pose_xy: np.ndarray, yaw_rad: float, half_length_m: float = 0.25
) -> np.ndarray:
    """Body-to-world rotation of a rover resting on the ground at ``pose_xy`` facing ``yaw_rad``.

    The body's z axis is the normal of the ground plane through the heights at ``pose +- half_length``
    along x and y (central differences on the triangle surface); x is the heading projected onto
    that plane.
    """
    x, y = (float(v) for v in np.asarray(pose_xy, dtype=float).reshape(2))
    hl = half_length_m
    pts = np.array([[x + hl, y], [x - hl, y], [x, y + hl], [x, y - hl]])
    z = truth.height_at(pts, method="triangles")
    gx = (z[0] - z[1]) / (2 * hl)
    gy = (z[2] - z[3]) / (2 * hl)
    up = np.array([-gx, -gy, 1.0])
    up /= np.linalg.norm(up)
    fwd = np.array([math.cos(yaw_rad), math.sin(yaw_rad), 0.0])
    fwd -= up * float(fwd @ up)
    fwd /= np.linalg.norm(fwd)
    return np.stack([fwd, np.cross(up, fwd), up], axis=-1)


@dataclass(frozen=True, eq=False)
class ScanResult:
    """One scan.

    Attributes
    ----------
    origin
        Sensor position ``(3,)`` in world metres.
    yaw_rad
        Heading of the fan's centre.
    directions
        ``(n, 3)`` unit ray directions.
    distance_m
        Range to the hit (``range_m`` for a miss).
    points
        ``(n, 3)`` hit points in world metres (the ray's end for a miss).
    hit
        Whether each ray hit something within range.
    kind
        ``MISS``, ``GROUND`` or ``ROCK``.
    rock_index
        Index into ``truth.rocks`` of the rock hit, else ``-1``.
    """

    origin: np.ndarray
    yaw_rad: float
    directions: np.ndarray
    distance_m: np.ndarray
    points: np.ndarray
    hit: np.ndarray
    kind: np.ndarray
    rock_index: np.ndarray

    @property
    def hit_points(self) -> np.ndarray:
        """``(m, 3)`` points of the rays that hit."""
        return self.points[self.hit]


@numba.njit(cache=True)
def _ray_ellipsoid(o: np.ndarray, d: np.ndarray, cx: float, cy: float, cz: float, a: float, c: float) -> float:
    """Smallest ``t > 0`` where the ray meets the ellipsoid ``((x-cx)/a)^2 + ((y-cy)/a)^2 + ((z-cz)/c)^2 = 1``."""
    px = (o[0] - cx) / a
    py = (o[1] - cy) / a
    pz = (o[2] - cz) / c
    dx = d[0] / a
    dy = d[1] / a
    dz = d[2] / c
    qa = dx * dx + dy * dy + dz * dz
    qb = 2.0 * (px * dx + py * dy + pz * dz)
    qc = px * px + py * py + pz * pz - 1.0
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return np.inf
    sq = math.sqrt(disc)
    t0 = (-qb - sq) / (2.0 * qa)
    if t0 > 0.0:
        return t0
    t1 = (-qb + sq) / (2.0 * qa)
    return t1 if t1 > 0.0 else np.inf


@numba.njit(cache=True)
def _march(z: np.ndarray, sp: float, zmax: float, gmax: float, o: np.ndarray, dirs: np.ndarray, rocks: np.ndarray,
           range_m: float, min_step_m: float, triangles: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = dirs.shape[0]
    dist = np.full(n, range_m)
    kind = np.zeros(n, dtype=np.int8)
    rid = np.full(n, -1, dtype=np.int64)
    xmax = (z.shape[1] - 1) * sp
    ymax = (z.shape[0] - 1) * sp
    for k in range(n):
        d = dirs[k]
        tbest = np.inf
        for j in range(rocks.shape[0]):
            t = _ray_ellipsoid(o, d, rocks[j, 0], rocks[j, 1], rocks[j, 2], rocks[j, 3], rocks[j, 4])
            if t < tbest:
                tbest = t
                rid[k] = int(rocks[j, 5])
        tend = min(tbest, range_m)
        # Ground: Lipschitz march (the surface rises at most gmax per metre, so a step of
        # f / (|dz| + gmax |dxy|) cannot jump over a crossing), the crossing refined by bisection.
        lip = abs(d[2]) + gmax * math.sqrt(d[0] * d[0] + d[1] * d[1]) + 1e-12
        tprev = 0.0
        fprev = o[2] - surface_height(z, sp, o[0], o[1], triangles)
        tground = np.inf
        if fprev <= 0.0:
            tground = 0.0
        else:
            while tprev < tend:
                t = min(tprev + max(fprev / lip, min_step_m), tend)
                x = o[0] + t * d[0]
                y = o[1] + t * d[1]
                zr = o[2] + t * d[2]
                if x < 0.0 or y < 0.0 or x > xmax or y > ymax or (zr > zmax and d[2] >= 0.0):
                    break
                f = zr - surface_height(z, sp, x, y, triangles)
                if f <= 0.0:
                    lo, hi = tprev, t
                    for _ in range(60):
                        mid = 0.5 * (lo + hi)
                        fm = o[2] + mid * d[2] - surface_height(z, sp, o[0] + mid * d[0], o[1] + mid * d[1],
                                                                triangles)
                        if fm > 0.0:
                            lo = mid
                        else:
                            hi = mid
                        if hi - lo < 1e-7:
                            break
                    tground = 0.5 * (lo + hi)
                    break
                tprev = t
                fprev = f
        if tground < tend:
            dist[k] = tground
            kind[k] = 1
            rid[k] = -1
        elif tbest <= range_m:
            dist[k] = tbest
            kind[k] = 2
        else:
            rid[k] = -1
    return dist, kind, rid


def _rock_table(truth: GroundTruth, origin: np.ndarray, range_m: float) -> np.ndarray:
    """``(m, 6)`` rocks that a ray of this length from ``origin`` can reach: x, y, z, a, c, index."""
    rk = truth.rocks
    if len(rk) == 0:
        return np.zeros((0, 6))
    r = rk.diameter_m / 2
    near = np.hypot(rk.x_m - origin[0], rk.y_m - origin[1]) <= range_m + r
    idx = np.flatnonzero(near)
    return np.ascontiguousarray(np.stack([rk.x_m[idx], rk.y_m[idx], rk.z_m[idx], r[idx], rk.height_m[idx],
                                          idx.astype(float)], axis=-1))


def scan(truth: GroundTruth, pose_xy: np.ndarray, yaw_rad: float, mast_z: float | None = None,
         sensor: RangeSensor | None = None, directions: np.ndarray | None = None,
         attitude: np.ndarray | str | None = "terrain") -> ScanResult:
    """Cast one scan from the mast against the ground truth (terrain triangles and rock ellipsoids).

    Parameters
    ----------
    truth
        The world.
    pose_xy
        Rover position ``(x, y)`` in world metres.
    yaw_rad
        Heading (CCW from +x).
    mast_z
        World height of the sensor, directly above ``pose_xy`` (default: the sensor sits
        ``mast_height_m`` along the body's up axis above the ground at ``pose_xy``).
    sensor
        Sensor parameters (default ``RangeSensor()``).
    directions
        ``(n, 3)`` unit world ray directions overriding the sensor's fan.
    attitude
        Body-to-world rotation (the simulator's body orientation); ``"terrain"`` (default) rests the
        rover on the ground plane (:func:`terrain_attitude`), so that on an uphill slope the fan
        pitches up with the rover; ``None`` keeps the fan level about ``yaw_rad``.
    """
    sensor = sensor if sensor is not None else RangeSensor()
    pose_xy = np.asarray(pose_xy, dtype=float).reshape(2)
    if isinstance(attitude, str):
        if attitude != "terrain":
            raise InputError(f"scan attitude must be a 3x3 rotation, 'terrain' or None, got {attitude!r}")
        rot = terrain_attitude(truth, pose_xy, float(yaw_rad))
    else:
        rot = _yaw_matrix(float(yaw_rad)) if attitude is None else np.asarray(attitude, dtype=float).reshape(3, 3)
    if mast_z is None:
        ground = float(truth.height_at(pose_xy, method="triangles"))
        origin = np.array([pose_xy[0], pose_xy[1], ground]) + sensor.mast_height_m * rot[:, 2]
    else:
        origin = np.array([pose_xy[0], pose_xy[1], float(mast_z)])
    dirs = sensor.directions(attitude=rot) if directions is None else np.asarray(directions, dtype=float)
    dirs = np.ascontiguousarray(dirs / np.linalg.norm(dirs, axis=-1, keepdims=True))
    dist, kind, rid = _march(truth.height_m, truth.spacing_m, truth.max_height_m, truth.max_gradient,
                             origin, dirs, _rock_table(truth, origin, sensor.range_m), sensor.range_m,
                             sensor.march_min_step_m, True)
    points = origin + dist[:, None] * dirs
    for a in (dirs, dist, points, kind, rid):
        a.setflags(write=False)
    return ScanResult(origin=origin, yaw_rad=float(yaw_rad), directions=dirs, distance_m=dist, points=points,
                      hit=kind > 0, kind=kind, rock_index=rid)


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
        """Add a scan's hits and re-estimate the cells they touch (and their neighbours)."""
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
            self._points[int(f)] = part.copy() if old is None else np.concatenate([old, part])
        touched = np.zeros(self.shape, dtype=bool)
        touched.flat[uniq] = True
        pad = np.pad(touched, 1)
        affected = np.zeros_like(touched)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                affected |= pad[1 + dr : h + 1 + dr, 1 + dc : w + 1 + dc]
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
        xc, yc = (c + 0.5) * s, (r + 0.5) * s
        a = np.stack([np.ones(len(block)), block[:, 0] - xc, block[:, 1] - yc], axis=-1)
        # Ground plane: start from the orbital tilt through the block's low hits, then refit to the
        # hits within half a step limit of the plane (rocks stand above it and are left out).
        g0 = np.array([0.0, self._orbital_gx[r, c], self._orbital_gy[r, c]])
        coef = g0.copy()
        coef[0] = float(np.quantile(block[:, 2] - a @ g0, GROUND_QUANTILE))
        rank = 3
        for _ in range(PLANE_REFITS):
            keep = np.abs(block[:, 2] - a @ coef) < 0.5 * self.step_limit_m
            if keep.sum() < 3:
                break
            new, _, rank, _ = np.linalg.lstsq(a[keep], block[keep, 2], rcond=None)
            if rank < 3:
                break
            coef = new
        gx, gy = float(coef[1]), float(coef[2])  # the orbital tilt when the hits cannot fix a plane
        slope = math.degrees(math.atan(math.hypot(gx, gy)))
        detrended = own[:, 2] - gx * (own[:, 0] - xc) - gy * (own[:, 1] - yc)
        block_z = block[:, 2] - gx * (block[:, 0] - xc) - gy * (block[:, 1] - yc)
        local = _local_step(np.ascontiguousarray(own[:, :2]), detrended, np.ascontiguousarray(block[:, :2]),
                            block_z, self.step_window_m)
        above = float(detrended.max() - coef[0])
        step = max(local, above)
        self.seen[r, c] = True
        self.step_m[r, c] = step
        self.slope_deg[r, c] = slope
        self.elevation_m[r, c] = float(np.median(detrended))
        too_steep = self.max_slope_deg is not None and slope > self.max_slope_deg
        self.blocked[r, c] = bool(self.map_obstacle[r, c] or step > self.step_limit_m or too_steep)


__all__ = ["GROUND", "MISS", "ROCK", "SEEN_BLOCKED", "SEEN_FREE", "UNSEEN", "BeliefMap", "BeliefUpdate",
           "RangeSensor", "ScanResult", "scan", "terrain_attitude"]
