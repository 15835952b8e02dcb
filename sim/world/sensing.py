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

from planner.errors import InputError
from sim.world.truth import GroundTruth, surface_height

#: What a ray hit (:attr:`ScanResult.kind`).
MISS, GROUND, ROCK = 0, 1, 2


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
    n_azimuth: int = 45
    n_elevation: int = 20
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


__all__ = ["GROUND", "MISS", "ROCK", "RangeSensor", "ScanResult", "scan", "terrain_attitude"]
