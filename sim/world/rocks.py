"""Hidden rocks: the Golombek & Rapp (1997) size-frequency model, sampling, placement, hazard cells."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numba
import numpy as np

if TYPE_CHECKING:
    from sim.world.truth import GroundTruth

#: Points of the tabulated cumulative number density used for inverse-transform sampling.
_CDF_POINTS = 4097
HAZARD = "hazard"
DRIVABLE = "drivable"


def golombek_q(k: float) -> float:
    """Golombek & Rapp (1997) exponent ``q(k) = 1.79 + 0.152 / k`` (1/m)."""
    return 1.79 + 0.152 / k


def cumulative_area_fraction(k: float, diameter_m: np.ndarray | float) -> np.ndarray | float:
    """``F_k(D) = k exp(-q(k) D)``: fraction of the ground covered by rocks of diameter ``>= D``."""
    if k <= 0:
        return np.zeros_like(np.asarray(diameter_m, dtype=float)) if np.ndim(diameter_m) else 0.0
    return k * np.exp(-golombek_q(k) * np.asarray(diameter_m, dtype=float))


def _count_antiderivative(q: float, d: np.ndarray) -> np.ndarray:
    """Antiderivative of ``exp(-q D) / D^2``: ``-exp(-q D) / D + q E1(q D)``."""
    from scipy import special  # imported here: 0.3 s at start-up, and only a ground truth with rocks needs it

    d = np.asarray(d, dtype=float)
    return -np.exp(-q * d) / d + q * special.exp1(q * d)


def rock_number_density(k: float, dmin_m: float, dmax_m: float) -> float:
    """Rocks per square metre with diameters in ``[dmin_m, dmax_m]``.

    ``integral (-dF/dD) / (pi D^2 / 4) dD = (4 k q / pi) integral exp(-q D) / D^2 dD``.
    """
    if k <= 0 or dmax_m <= dmin_m:
        return 0.0
    q = golombek_q(k)
    a = _count_antiderivative(q, np.array([dmin_m, dmax_m]))
    return float(4.0 * k * q / math.pi * (a[1] - a[0]))


def sample_rock_diameters(
    rng: np.random.Generator, k: float, dmin_m: float, dmax_m: float, area_m2: float
) -> np.ndarray:
    """Diameters of the rocks on ``area_m2`` of ground (Poisson count, inverse-transform sizes).

    Returns
    -------
    numpy.ndarray
        Diameters in metres, sorted largest first.
    """
    lam = rock_number_density(k, dmin_m, dmax_m) * area_m2
    if lam <= 0:
        return np.zeros(0)
    n = int(rng.poisson(lam))
    grid = np.geomspace(dmin_m, dmax_m, _CDF_POINTS)
    cdf = _count_antiderivative(golombek_q(k), grid)
    cdf = (cdf - cdf[0]) / (cdf[-1] - cdf[0])
    d = np.interp(rng.random(n), cdf, grid)
    return np.sort(d)[::-1].copy()


@dataclass(frozen=True, eq=False)
class Rocks:
    """Hidden rocks (arrays of equal length, largest first).

    Attributes
    ----------
    x_m, y_m
        Centre in the world frame.
    z_m
        Centre of the ellipsoid = ground height at ``(x, y)``.
    diameter_m
        Footprint diameter ``D`` (horizontal semi-axes ``D/2``).
    height_m
        Height above the ground (vertical semi-axis).
    buried_m
        Depth of the rock's bottom below the ground (= ``height_m``: the lower half is buried).
    hazard
        Taller than the drivable step limit.
    """

    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    diameter_m: np.ndarray
    height_m: np.ndarray
    buried_m: np.ndarray
    hazard: np.ndarray

    def __post_init__(self) -> None:
        for f in fields(self):
            getattr(self, f.name).setflags(write=False)

    def __len__(self) -> int:
        return int(self.x_m.shape[0])

    @property
    def kind(self) -> np.ndarray:
        """``"hazard"`` or ``"drivable"`` per rock."""
        return np.where(self.hazard, HAZARD, DRIVABLE)

    @property
    def semi_axes_m(self) -> np.ndarray:
        """``(n, 3)`` ellipsoid semi-axes ``(D/2, D/2, height)``."""
        return np.stack([self.diameter_m / 2, self.diameter_m / 2, self.height_m], axis=-1)

    def as_array(self) -> np.ndarray:
        """``(n, 6)`` array of ``x_m, y_m, z_m, diameter_m, height_m, buried_m``."""
        return np.stack([self.x_m, self.y_m, self.z_m, self.diameter_m, self.height_m, self.buried_m], axis=-1)


@numba.njit(cache=True)
def _footprint_hits(forbidden: np.ndarray, s: float, x: float, y: float, r: float) -> bool:
    """Whether a disc overlaps a forbidden cell or leaves the grid."""
    h, w = forbidden.shape
    if x - r < 0 or y - r < 0 or x + r > w * s or y + r > h * s:
        return True
    c0 = int(math.floor((x - r) / s))
    c1 = min(int(math.floor((x + r) / s)), w - 1)
    r0 = int(math.floor((y - r) / s))
    r1 = min(int(math.floor((y + r) / s)), h - 1)
    for row in range(r0, r1 + 1):
        for col in range(c0, c1 + 1):
            if not forbidden[row, col]:
                continue
            dx = max(col * s - x, 0.0, x - (col + 1) * s)
            dy = max(row * s - y, 0.0, y - (row + 1) * s)
            if dx * dx + dy * dy < r * r:
                return True
    return False


@numba.njit(cache=True)
def _place_rocks(forbidden: np.ndarray, s: float, diam: np.ndarray, cand: np.ndarray,
                 bucket_m: float) -> np.ndarray:
    """Index of the accepted candidate of each rock (``-1``: dropped); rocks are largest first."""
    h, w = forbidden.shape
    n, tries = cand.shape[0], cand.shape[1]
    nbx = int(math.ceil(w * s / bucket_m)) + 1
    nby = int(math.ceil(h * s / bucket_m)) + 1
    head = np.full(nbx * nby, -1, dtype=np.int64)
    nxt = np.full(n, -1, dtype=np.int64)
    px = np.empty(n)
    py = np.empty(n)
    chosen = np.full(n, -1, dtype=np.int64)
    for i in range(n):
        r = diam[i] / 2
        for t in range(tries):
            x = cand[i, t, 0]
            y = cand[i, t, 1]
            if _footprint_hits(forbidden, s, x, y, r):
                continue
            bx = int(x / bucket_m)
            by = int(y / bucket_m)
            clash = False
            for ey in range(max(by - 1, 0), min(by + 2, nby)):
                for ex in range(max(bx - 1, 0), min(bx + 2, nbx)):
                    j = head[ey * nbx + ex]
                    while j >= 0 and not clash:
                        rr = r + diam[j] / 2
                        if (px[j] - x) ** 2 + (py[j] - y) ** 2 < rr * rr:
                            clash = True
                        j = nxt[j]
            if clash:
                continue
            chosen[i] = t
            px[i] = x
            py[i] = y
            b = by * nbx + bx
            nxt[i] = head[b]
            head[b] = i
            break
    return chosen


def rock_cells(truth: GroundTruth, shape: tuple[int, int] | None = None, cell_size_m: float | None = None,
               hazard_only: bool = True) -> np.ndarray:
    """Mask of cells that a (hazard) rock's footprint disc overlaps (with positive area)."""
    shape = shape if shape is not None else truth.shape
    s = float(cell_size_m if cell_size_m is not None else truth.cell_size_m)
    mask = np.zeros(shape, dtype=bool)
    rk = truth.rocks
    sel = rk.hazard if hazard_only else np.ones(len(rk), dtype=bool)
    _mark_discs(mask, s, rk.x_m[sel].copy(), rk.y_m[sel].copy(), (rk.diameter_m[sel] / 2).copy())
    return mask


@numba.njit(cache=True)
def _mark_discs(mask: np.ndarray, s: float, x: np.ndarray, y: np.ndarray, r: np.ndarray) -> None:
    h, w = mask.shape
    for n in range(x.shape[0]):
        c0 = max(int(math.floor((x[n] - r[n]) / s)), 0)
        c1 = min(int(math.floor((x[n] + r[n]) / s)), w - 1)
        r0 = max(int(math.floor((y[n] - r[n]) / s)), 0)
        r1 = min(int(math.floor((y[n] + r[n]) / s)), h - 1)
        for row in range(r0, r1 + 1):
            for col in range(c0, c1 + 1):
                dx = max(col * s - x[n], 0.0, x[n] - (col + 1) * s)
                dy = max(row * s - y[n], 0.0, y[n] - (row + 1) * s)
                if dx * dx + dy * dy < r[n] * r[n]:
                    mask[row, col] = True


@numba.njit(cache=True)
def _mark_reach(mask: np.ndarray, s: float, x: np.ndarray, y: np.ndarray, reach: np.ndarray) -> None:
    """Mark the cell holding each point and every cell whose centre lies within ``reach`` of it."""
    h, w = mask.shape
    for n in range(x.shape[0]):
        row0, col0 = int(math.floor(y[n] / s)), int(math.floor(x[n] / s))
        if 0 <= row0 < h and 0 <= col0 < w:
            mask[row0, col0] = True
        c0 = max(int(math.floor((x[n] - reach[n]) / s - 0.5)), 0)
        c1 = min(int(math.ceil((x[n] + reach[n]) / s - 0.5)), w - 1)
        r0 = max(int(math.floor((y[n] - reach[n]) / s - 0.5)), 0)
        r1 = min(int(math.ceil((y[n] + reach[n]) / s - 0.5)), h - 1)
        for row in range(r0, r1 + 1):
            for col in range(c0, c1 + 1):
                dx = (col + 0.5) * s - x[n]
                dy = (row + 0.5) * s - y[n]
                if dx * dx + dy * dy < reach[n] * reach[n]:
                    mask[row, col] = True


def hazard_cells(truth: GroundTruth, clearance_m: float | None = None) -> np.ndarray:
    """The omniscient hazard map: the cells a rover driving through cell centres cannot use.

    A hazard rock blocks the cell that holds its centre and every cell whose centre lies within
    ``D / 2 + clearance_m`` of it (the rover's half width: a rover on that centre would touch it).
    A rock that only clips a cell's corner leaves the cell free, as it leaves the rover's track.

    Parameters
    ----------
    truth
        The ground truth.
    clearance_m
        Half the rover's width (default: :attr:`GroundTruth.rover_half_width_m`).
    """
    rover = truth.rover_half_width_m if clearance_m is None else float(clearance_m)
    rk = truth.rocks
    sel = np.flatnonzero(rk.hazard)
    mask = np.zeros(truth.shape, dtype=bool)
    if len(sel):
        _mark_reach(mask, truth.cell_size_m, rk.x_m[sel], rk.y_m[sel], 0.5 * rk.diameter_m[sel] + rover)
    return mask


def rock_area_fraction(truth: GroundTruth, min_diameter_m: float = 0.0, hazard_only: bool = False) -> float:
    """Fraction of the free area covered by hidden rocks' footprints (``pi D^2 / 4``) with ``D >= min``."""
    rk = truth.rocks
    sel = rk.diameter_m >= min_diameter_m
    if hazard_only:
        sel &= rk.hazard
    if truth.free_area_m2 <= 0:
        return 0.0
    return float(np.sum(math.pi * rk.diameter_m[sel] ** 2 / 4) / truth.free_area_m2)


def hazard_rocks_per_100m2(truth: GroundTruth) -> float:
    """Hazard rocks per 100 m^2 of free area."""
    if truth.free_area_m2 <= 0:
        return 0.0
    return float(np.count_nonzero(truth.rocks.hazard) / truth.free_area_m2 * 100.0)


def hazard_cell_fraction(truth: GroundTruth) -> float:
    """Fraction of the map's free cells (not obstacles) that hold a hazard rock."""
    free = ~truth.obstacle
    return float(np.count_nonzero(hazard_cells(truth) & free) / max(np.count_nonzero(free), 1))
