"""Height fields of the ground truth: the orbital surface at the fine spacing, DEM error, roughness, and
the heightfield's own interpolation (MuJoCo's triangles)."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def surface_height(z: np.ndarray, sp: float, x: float, y: float, triangles: bool) -> float:
    nr, nc = z.shape
    u = min(max(x / sp, 0.0), nc - 1.0)
    v = min(max(y / sp, 0.0), nr - 1.0)
    j = min(int(u), nc - 2)
    i = min(int(v), nr - 2)
    fu = u - j
    fv = v - i
    z00 = z[i, j]
    z01 = z[i, j + 1]
    z10 = z[i + 1, j]
    z11 = z[i + 1, j + 1]
    if triangles:
        if fu >= fv:
            return z00 + fu * (z01 - z00) + fv * (z11 - z01)
        return z00 + fv * (z10 - z00) + fu * (z11 - z10)
    return (z00 * (1 - fu) + z01 * fu) * (1 - fv) + (z10 * (1 - fu) + z11 * fu) * fv


@numba.njit(cache=True)
def _height_at_many(z: np.ndarray, sp: float, x: np.ndarray, y: np.ndarray, triangles: bool) -> np.ndarray:
    out = np.empty(x.shape[0])
    for n in range(x.shape[0]):
        out[n] = surface_height(z, sp, x[n], y[n], triangles)
    return out


def orbital_vertices(elevation_m: np.ndarray, cell_size_m: float, upsample: int) -> np.ndarray:
    """Cell-centred elevation interpolated bilinearly (edges clamped) onto the fine vertices.

    The same surface as ``sim.scene.hfield_vertices`` (a test checks it): a vertex on a cell
    centre carries that cell's elevation exactly.
    """
    elevation_m = np.asarray(elevation_m, dtype=float)
    h, w = elevation_m.shape
    # Vertex j sits at x = j * s / u; cell-centre coordinate u_c = x / s - 0.5 (see planner.grid).
    cu = np.clip(np.arange(upsample * w + 1) / upsample - 0.5, 0.0, w - 1.0)
    cv = np.clip(np.arange(upsample * h + 1) / upsample - 0.5, 0.0, h - 1.0)
    j0 = np.minimum(np.floor(cu).astype(np.int64), max(w - 2, 0))
    i0 = np.minimum(np.floor(cv).astype(np.int64), max(h - 2, 0))
    fu = cu - j0
    fv = cv - i0
    j1 = np.minimum(j0 + 1, w - 1)
    i1 = np.minimum(i0 + 1, h - 1)
    e = elevation_m
    top = e[np.ix_(i0, j0)] * (1 - fu) + e[np.ix_(i0, j1)] * fu
    bot = e[np.ix_(i1, j0)] * (1 - fu) + e[np.ix_(i1, j1)] * fu
    return top * (1 - fv)[:, None] + bot * fv[:, None]


def _rescale(field: np.ndarray, rms: float) -> np.ndarray:
    field = field - field.mean()
    now = math.sqrt(float(np.mean(field**2)))
    return field * (rms / now) if now > 0 else field


def _filtered_noise(rng: np.random.Generator, shape: tuple[int, int], spacing_m: float, pad: int,
                    amplitude: object) -> np.ndarray:
    """White noise on a grid padded by ``pad`` vertices, filtered by ``amplitude(f)`` (f in 1/m)."""
    nr, nc = shape[0] + 2 * pad, shape[1] + 2 * pad
    noise = rng.standard_normal((nr, nc))
    fy = np.fft.fftfreq(nr, d=spacing_m)[:, None]
    fx = np.fft.rfftfreq(nc, d=spacing_m)[None, :]
    amp = amplitude(np.hypot(fx, fy))  # type: ignore[operator]
    field = np.fft.irfft2(np.fft.rfft2(noise) * amp, s=(nr, nc))
    return field[pad : pad + shape[0], pad : pad + shape[1]]


def dem_error_field(rng: np.random.Generator, shape: tuple[int, int], spacing_m: float,
                    rms_m: float, corr_m: float) -> np.ndarray:
    """Smooth Gaussian random field with covariance ``rms^2 exp(-r^2 / corr^2)`` (exact RMS)."""
    if rms_m == 0:
        return np.zeros(shape)
    pad = int(math.ceil(3 * corr_m / spacing_m))
    field = _filtered_noise(rng, shape, spacing_m, pad,
                            lambda f: np.exp(-((2 * math.pi * f) ** 2) * corr_m**2 / 8.0))
    return _rescale(field, rms_m)


def roughness_field(rng: np.random.Generator, shape: tuple[int, int], spacing_m: float, rms_m: float,
                    hurst: float, wavelength_m: float) -> np.ndarray:
    """Fractal surface, amplitude ``(f^2 + f0^2)^(-(H+1)/2)``, ``f0 = 1 / wavelength`` (exact RMS)."""
    if rms_m == 0:
        return np.zeros(shape)
    pad = int(math.ceil(2 * wavelength_m / spacing_m))
    f0 = 1.0 / wavelength_m
    field = _filtered_noise(rng, shape, spacing_m, pad, lambda f: (f**2 + f0**2) ** (-(hurst + 1.0) / 2.0))
    return _rescale(field, rms_m)
