"""Terrain and obstacle generators (seeded, reproducible).

* :func:`spectral_terrain` -- fractional-Brownian surface by spectral synthesis: white noise
  filtered by a power-law amplitude spectrum ``|k|^-(H+1)`` (power ``|k|^-(2H+2)``).
* :func:`add_craters` -- bowl-shaped craters with raised rims (depth ~ 0.2 D, rim ~ 0.036 D).
* :func:`random_obstacles` -- an exact fraction of random rock cells, redrawn from the same
  generator until start and goal are connected.

Map files load in :mod:`planner.mapfile` (``.npz``) and :mod:`planner.dem` (GeoTIFF, PDS3).
"""

from __future__ import annotations

import logging

import numpy as np
from numba import njit

from planner.errors import InputError

log = logging.getLogger(__name__)

#: Maximum redraws of an obstacle layout before giving up on connecting start and goal.
MAX_LAYOUT_DRAWS = 1000


def spectral_terrain(
    shape: tuple[int, int], hurst: float, rng: np.random.Generator, cutoff_cells: float = 0.0
) -> np.ndarray:
    """Fractal surface of the given shape, normalised to [0, 1].

    Parameters
    ----------
    shape
        ``(rows, cols)``.
    hurst
        Hurst exponent in (0, 1]; larger is smoother (Mars-like terrain: about 0.8).
    rng
        Source of randomness.
    cutoff_cells
        Gaussian roll-off ``exp(-(k * cutoff)^2)`` of wavelengths shorter than about this many
        cells (0 keeps the pure power law). Rocks stand for the roughness it removes.
    """
    rows, cols = shape
    n = 2 * max(rows, cols)  # synthesise on a larger square to avoid periodic edges
    noise = rng.standard_normal((n, n))
    ky = np.fft.fftfreq(n)[:, None]
    kx = np.fft.fftfreq(n)[None, :]
    k = np.hypot(kx, ky)
    k[0, 0] = 1.0
    amp = k ** (-(hurst + 1.0)) * np.exp(-((k * cutoff_cells) ** 2))
    amp[0, 0] = 0.0
    field = np.real(np.fft.ifft2(np.fft.fft2(noise) * amp))[:rows, :cols]
    return normalise(field)


def normalise(a: np.ndarray) -> np.ndarray:
    """Min-max normalise to [0, 1] (a constant array becomes zeros)."""
    lo, hi = float(a.min()), float(a.max())
    return (a - lo) / (hi - lo) if hi > lo else np.zeros_like(a, dtype=float)


def add_craters(
    elevation_m: np.ndarray,
    cell_size_m: float,
    rng: np.random.Generator,
    count: int,
    diameter_range_m: tuple[float, float] = (6.0, 30.0),
) -> np.ndarray:
    """Add ``count`` craters with raised rims; diameters follow a power law (more small ones).

    Profile of a crater of radius ``R`` at distance ``r``: inside, a parabolic bowl from
    ``-0.2 D`` at the centre up to the rim height ``0.036 D`` at ``r = R``; outside, the rim
    decays as ``(R / r)^3``.
    """
    rows, cols = elevation_m.shape
    yy, xx = np.mgrid[0:rows, 0:cols].astype(float) * cell_size_m
    out = elevation_m.astype(float).copy()
    dmin, dmax = diameter_range_m
    for _ in range(count):
        u = rng.random()
        d = dmin * (dmax / dmin) ** (u**2)  # skewed towards small craters
        cx = rng.uniform(0, cols * cell_size_m)
        cy = rng.uniform(0, rows * cell_size_m)
        r = np.hypot(xx - cx, yy - cy)
        big_r = d / 2
        depth, rim = 0.2 * d, 0.036 * d
        inside = r < big_r
        prof = np.where(inside, -depth + (depth + rim) * (r / big_r) ** 2,
                        rim * (big_r / np.maximum(r, 1e-9)) ** 3)
        out += prof
    return out


def flatten_pads(
    elevation_m: np.ndarray, cells: list[tuple[int, int]], radius_cells: float = 6.0
) -> np.ndarray:
    """Blend the terrain towards its local mean around each cell (a level landing/target pad)."""
    rows, cols = elevation_m.shape
    yy, xx = np.mgrid[0:rows, 0:cols].astype(float)
    out = elevation_m.astype(float).copy()
    for r, c in cells:
        d = np.hypot(yy - r, xx - c)
        near = d <= radius_cells
        level = float(out[near].mean())
        t = np.clip(d / radius_cells, 0.0, 1.0)
        w = t * t * (3 - 2 * t)  # smoothstep: 0 at the cell, 1 at the pad's edge
        out = w * out + (1 - w) * level
    return out


def free_cells_connected(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> bool:
    """Whether ``start`` and ``goal`` are connected through ``free`` cells.

    4-connectivity is used: with the corner rule every diagonal move passes through two free side
    cells, so 4-connected is exactly connected-without-corner-cutting (and implies connected with
    corner cutting).

    A compiled flood fill from ``start`` (:func:`_reaches4`), which stops when it reaches ``goal``;
    ``scipy.ndimage.label`` answers the same (the tests compare them), but importing
    ``scipy.ndimage`` costs 0.30-0.38 s (``python -X importtime -c "import numpy, scipy.ndimage"``)
    at every start of a planning command or sweep.
    """
    free = np.ascontiguousarray(free, dtype=np.bool_)
    if not (free[start] and free[goal]):
        return False
    return bool(_reaches4(free, int(start[0]), int(start[1]), int(goal[0]), int(goal[1])))


@njit(cache=True)
def _reaches4(free: np.ndarray, r0: int, c0: int, r1: int, c1: int) -> bool:
    """Depth-first flood fill of the 4-connected free cells from ``(r0, c0)``: whether it reaches
    ``(r1, c1)``. Every cell is pushed at most once (marked when pushed), so the stack needs one
    slot per cell."""
    rows, cols = free.shape
    seen = np.zeros((rows, cols), np.bool_)
    stack = np.empty((rows * cols, 2), np.int64)
    seen[r0, c0] = True
    stack[0, 0], stack[0, 1] = r0, c0
    top = 1
    while top > 0:
        top -= 1
        r, c = stack[top, 0], stack[top, 1]
        if r == r1 and c == c1:
            return True
        for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < rows and 0 <= cc < cols and free[rr, cc] and not seen[rr, cc]:
                seen[rr, cc] = True
                stack[top, 0], stack[top, 1] = rr, cc
                top += 1
    return False


def random_obstacles(
    shape: tuple[int, int],
    fraction: float,
    rng: np.random.Generator,
    start: tuple[int, int],
    goal: tuple[int, int],
    passable: np.ndarray | None = None,
) -> np.ndarray:
    """An obstacle mask with ``round(fraction * H * W)`` rocks, never on start or goal.

    The layout is redrawn from ``rng`` until start and goal are connected through cells that are
    free of rocks and (when ``passable`` is given, e.g. the slope mask) passable.

    Raises
    ------
    InputError
        If ``fraction`` is outside [0, 1) or no connected layout is found.
    """
    if not 0.0 <= fraction < 1.0:
        raise InputError(f"obstacle fraction must lie in [0, 1), got {fraction}")
    rows, cols = shape
    n = rows * cols
    candidates = np.setdiff1d(np.arange(n), [start[0] * cols + start[1], goal[0] * cols + goal[1]])
    count = min(int(round(fraction * n)), len(candidates))
    base = np.ones(shape, dtype=bool) if passable is None else np.asarray(passable, dtype=bool)
    for attempt in range(MAX_LAYOUT_DRAWS):
        mask = np.zeros(n, dtype=bool)
        mask[rng.choice(candidates, size=count, replace=False)] = True
        mask = mask.reshape(shape)
        if free_cells_connected(base & ~mask, start, goal):
            if attempt:
                log.debug("obstacle layout connected after %d redraws", attempt)
            return mask
    raise InputError(
        f"no obstacle layout with fraction {fraction} connects start {start} and goal {goal} "
        f"after {MAX_LAYOUT_DRAWS} draws"
    )
