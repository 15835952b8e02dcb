"""Terrain and obstacle generators (seeded, reproducible) and map-file loading.

* :func:`spectral_terrain` -- fractional-Brownian surface by spectral synthesis: white noise
  filtered by a power-law amplitude spectrum ``|k|^-(H+1)`` (power ``|k|^-(2H+2)``).
* :func:`add_craters` -- bowl-shaped craters with raised rims (depth ~ 0.2 D, rim ~ 0.036 D).
* :func:`random_obstacles` -- an exact fraction of random rock cells, redrawn from the same
  generator until start and goal are connected.
* :func:`load_npz` -- ``.npz`` maps (``occupancy``, ``elevation``, optional ``cell_size_m``,
  ``start``, ``goal``), never unpickled; every member's header is checked before it is read.
* :func:`load_dem` -- GeoTIFF / PDS3 ``.IMG`` DEMs through rasterio (optional extra ``dem``): a
  window of the file, resampled to square cells, with its no-data cells marked.
"""

from __future__ import annotations

import logging
import math
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.costmap import check_grid_size, check_layer_shapes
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
    """
    from scipy import ndimage  # imported here: it costs 0.6 s at start-up (every sweep worker)

    if not (free[start] and free[goal]):
        return False
    labels, _ = ndimage.label(free)
    return bool(labels[start] == labels[goal])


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



#: What each member of an ``.npz`` map may hold: allowed dtype kinds (``b`` bool, ``i``/``u``
#: integers, ``f`` floats) and a description of the allowed shape.
NPZ_MEMBERS: dict[str, tuple[str, str]] = {
    "occupancy": ("biuf", "a 2-D array"),
    "elevation": ("biuf", "a 2-D array"),
    "cell_size_m": ("iuf", "a single number"),
    "start": ("iuf", "two numbers (row, col)"),
    "goal": ("iuf", "two numbers (row, col)"),
}


def _npz_header(zf: zipfile.ZipFile, member: str) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype of one ``.npy`` member, read from its header without loading the data."""
    with zf.open(member) as fh:
        version = np.lib.format.read_magic(fh)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
        else:  # 3.0 only adds UTF-8 field names of structured dtypes, which a map never holds
            raise InputError(f"member {member} has .npy format version {version[0]}.{version[1]}; "
                             "maps use version 1.0 or 2.0")
    return tuple(int(n) for n in shape), dtype


def _check_npz_header(where: str, key: str, shape: tuple[int, ...], dtype: np.dtype) -> None:
    """Refuse a member whose header does not describe what ``key`` may be (before reading it)."""
    kinds, what = NPZ_MEMBERS[key]
    if dtype.hasobject:
        raise InputError(f"{where}: '{key}' holds Python objects, which would need unpickling; "
                         "maps must be plain numeric arrays")
    if dtype.kind not in kinds or dtype.fields is not None or dtype.subdtype is not None:
        allowed = "booleans or real numbers" if "b" in kinds else "real numbers (not booleans)"
        raise InputError(f"{where}: '{key}' must hold {allowed}, got dtype {dtype}")
    size = math.prod(shape)
    if key == "cell_size_m" and not (size == 1 and len(shape) <= 1):
        raise InputError(f"{where}: '{key}' must be {what}, got an array of shape {shape}")
    if key in ("start", "goal") and not (size == 2 and len(shape) <= 2):
        raise InputError(f"{where}: '{key}' must be {what}, got an array of shape {shape}")


def _whole_numbers(where: str, key: str, arr: np.ndarray) -> np.ndarray:
    """``arr`` as int64 when every value is a finite whole number, else an ``InputError``."""
    if arr.dtype.kind in "biu":
        return arr.astype(np.int64)
    bad = ~np.isfinite(arr) | (arr != np.trunc(np.where(np.isfinite(arr), arr, 0)))
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(f"{where}: '{key}' must hold whole numbers, got {arr[first].item()!r} at index {first} "
                         f"({int(bad.sum())} such value(s))")
    if np.abs(arr).max(initial=0) > 2**62:
        raise InputError(f"{where}: '{key}' holds a value too large for a grid index")
    return arr.astype(np.int64)


def load_npz(path: Path) -> dict[str, object]:
    """Read an ``.npz`` map.

    Returns ``occupancy`` (bool), ``elevation``, and when present ``cell_size_m`` (float) and
    ``start`` / ``goal`` (``(row, col)`` tuples). Every member's ``.npy`` header is checked before
    the member is read (a member claiming gigabytes is refused without allocating them):

    * ``occupancy`` -- 2-D, booleans or whole numbers (0 = free, anything else = rock); NaN or a
      fraction is refused rather than counted as a rock;
    * ``elevation`` -- 2-D, the shape of ``occupancy``, real numbers;
    * ``cell_size_m`` -- a single real number (shape ``()`` or ``(1,)``), finite and positive;
    * ``start`` / ``goal`` -- two real numbers holding whole values (``[0.7, 0.9]`` is refused);
    * any other member is ignored and never read.

    Raises
    ------
    InputError
        One line naming the file and the problem.
    """
    path = Path(path)
    where = f"map file {path}"
    if path.is_dir():
        raise InputError(f"map file {path} is a folder, not a file")
    if not path.is_file():
        raise InputError(f"map file {path} does not exist")
    try:
        with zipfile.ZipFile(path) as zf:
            names = {n.removesuffix(".npy"): n for n in zf.namelist()}
            for key in ("occupancy", "elevation"):
                if key not in names:
                    raise InputError(f"map file {path} has no '{key}' array")
            ignored = sorted(set(names) - set(NPZ_MEMBERS))
            if ignored:
                log.info("%s: ignoring member(s) %s", where, ", ".join(ignored))
            # Every header before any data: a huge, mistyped or mismatched member is refused
            # without allocating it.
            headers = {key: _npz_header(zf, names[key]) for key in NPZ_MEMBERS if key in names}
            for key, (shape, dtype) in headers.items():
                _check_npz_header(where, key, shape, dtype)
            check_layer_shapes(headers["occupancy"][0], headers["elevation"][0], f"{where}: ")
        out: dict[str, object] = {}
        with np.load(path, allow_pickle=False) as data:
            occ = np.asarray(data["occupancy"])
            elev = np.asarray(data["elevation"])
            raw = {key: np.asarray(data[key]) for key in ("cell_size_m", "start", "goal") if key in headers}
    except InputError:
        raise
    except MemoryError:
        raise InputError(f"map file {path} is too large to load in memory") from None
    except (zipfile.BadZipFile, OSError, ValueError, KeyError, EOFError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"map file {path} is not a valid .npz map: {msg}") from None
    out["occupancy"] = _whole_numbers(where, "occupancy", occ) != 0
    out["elevation"] = elev
    if "cell_size_m" in raw:
        cs = float(raw["cell_size_m"].reshape(()))
        if not (math.isfinite(cs) and cs > 0):
            raise InputError(f"{where}: cell size must be a positive number of metres, got {cs!r} "
                             "(member 'cell_size_m')")
        out["cell_size_m"] = cs
    for key in ("start", "goal"):
        if key in raw:
            v = _whole_numbers(where, key, raw[key].ravel())
            out[key] = (int(v[0]), int(v[1]))
    return out


@dataclass(frozen=True, eq=False)
class Dem:
    """A DEM window resampled to square cells, in the grid convention of :mod:`planner.grid`.

    Attributes
    ----------
    elevation_m
        ``(rows, cols)`` heights in metres; no-data cells hold the nearest valid height (so that
        slopes stay finite) and are flagged in ``nodata``.
    nodata
        ``(rows, cols)`` bool, True where the file has no data under the cell: unknown terrain,
        which the scenario makes an obstacle.
    cell_size_m
        Edge of the square cells.
    pixel_size_m
        ``(x, y)`` size of the file's pixels in metres.
    window
        ``(row0, col0, rows, cols)`` of the file's pixels the cells cover (file order: row 0 is
        the first line stored, the northern edge of a north-up raster).
    """

    elevation_m: np.ndarray
    nodata: np.ndarray
    cell_size_m: float
    pixel_size_m: tuple[float, float]
    window: tuple[int, int, int, int]

    @property
    def nodata_cells(self) -> int:
        """Number of cells with no data."""
        return int(self.nodata.sum())


#: Values at or below this are no-data even when the file declares no nodata value (HiRISE NULL
#: is -3.4028226550889045e38; the IEEE float32 special values sit next to it).
DEM_NULL_BELOW = -1e30

#: Pixels read per strip when resampling a DEM (bounds the memory of a read, not of the result).
DEM_STRIP_PIXELS = 1 << 22


def _overlap_weights(n_out: int, ratio: float):  # noqa: ANN202 (scipy.sparse matrix)
    """Sparse ``(n_out, n_in)`` matrix: the fraction of output cell ``j`` covered by pixel ``i``.

    Output cell ``j`` spans pixels ``[j * ratio, (j + 1) * ratio)`` (``ratio >= 1`` pixels per
    cell); ``n_in = ceil(n_out * ratio)`` pixels are needed.
    """
    from scipy import sparse

    eps = 1e-9
    n_in = max(1, math.ceil(n_out * ratio - eps))
    i = np.arange(n_in, dtype=float)
    j0 = np.floor(i / ratio).astype(np.int64)
    end0 = (j0 + 1) * ratio
    w0 = np.minimum(i + 1, end0) - i
    w1 = (i + 1) - end0
    rows = np.concatenate([j0, j0 + 1])
    cols = np.concatenate([np.arange(n_in), np.arange(n_in)])
    vals = np.concatenate([w0, w1]) / ratio
    keep = (vals > eps / ratio) & (rows < n_out)
    return sparse.csc_matrix((vals[keep], (rows[keep], cols[keep])), shape=(n_out, n_in))


def _dem_int(where: str, name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise InputError(f"{where}: window {name} must be an integer, got {value!r}")
    return int(value)


def load_dem(
    path: Path,
    window: tuple[int, int, int, int] | None = None,
    cell_size_m: float | None = None,
) -> Dem:
    """Read a window of a GeoTIFF or PDS3 ``.IMG`` DEM through rasterio (extra ``dem``).

    Only the window's pixels are read, in strips, so a HiRISE DTM tens of thousands of posts on a
    side is never loaded whole.

    Parameters
    ----------
    path
        The raster (for a PDS3 product with a detached label, the ``.LBL`` file). Band 1 is read;
        its scale and offset, when set, are applied; heights are taken as metres.
    window
        ``(row0, col0, rows, cols)`` in the file's pixels (row 0 = the first line stored); the
        default is the whole raster. It must lie inside the raster.
    cell_size_m
        Edge of the square planning cells. The default is the coarser pixel side, so that
        non-square pixels (say 1 m x 2 m) become square cells of the coarser side (2 m) by
        averaging along the finer axis. A cell smaller than the coarser pixel side is refused:
        upsampling would invent terrain. Each cell's height is the area-weighted mean of the
        pixels under it; a strip of the window narrower than one cell at its far (right or bottom)
        edge is dropped.

    Returns
    -------
    Dem
        In the grid convention (row 0 = the southern edge): a north-up raster's rows are flipped.

    Notes
    -----
    A cell is no-data (unknown) when any pixel under it is no-data: the raster's nodata value
    (PDS3 ``MISSING_CONSTANT``, GeoTIFF nodata tag), its mask, NaN/infinity, or a value at or
    below ``-1e30`` (HiRISE NULL -3.4028226550889045e38, when the file does not declare it). Their
    count is logged as a warning and available as ``Dem.nodata_cells``.

    Raises
    ------
    InputError
        rasterio missing, a file it cannot open, a rotated or degree-based (geographic)
        georeferencing, a window outside the raster, a cell finer than the pixels, a grid too large
        to plan, or a window with no valid data.
    """
    try:
        import rasterio
        from rasterio.enums import MaskFlags
        from rasterio.windows import Window
    except ImportError:
        raise InputError("reading DEMs needs rasterio: pip install 'rover-pareto[dem]'") from None
    path = Path(path)
    where = f"DEM file {path}"
    if path.is_dir():
        raise InputError(f"{where} is a folder, not a file")
    if not path.is_file():
        raise InputError(f"{where} does not exist")
    try:
        with warnings.catch_warnings():
            # an identity transform is refused below with a message; rasterio's warning would repeat it
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            with rasterio.open(path) as src:
                return _read_dem(src, where, window, cell_size_m, Window, MaskFlags)
    except InputError:
        raise
    except MemoryError:
        raise InputError(f"{where} is too large to resample in memory") from None
    except (rasterio.errors.RasterioError, OSError, ValueError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"{where} cannot be read as a DEM: {msg}") from None


def _read_dem(src, where: str, window, cell_size_m, window_cls, mask_flags) -> Dem:  # noqa: ANN001
    t = src.transform
    if t.b != 0 or t.d != 0:
        raise InputError(f"{where} has a rotated georeferencing; rotate it north-up first (gdalwarp)")
    if src.crs is None and t.is_identity:
        raise InputError(f"{where} has no georeferencing, so its pixel size in metres is unknown")
    factor = 1.0
    if src.crs is not None:
        if src.crs.is_geographic:
            raise InputError(f"{where} has pixels in degrees (a geographic CRS); reproject it to metres "
                             "(e.g. gdalwarp -t_srs with an equirectangular projection)")
        if src.crs.is_projected:
            factor = float(src.crs.linear_units_factor[1])
    px, py = abs(float(t.a)) * factor, abs(float(t.e)) * factor
    if not all(math.isfinite(v) and v > 0 for v in (px, py)):
        raise InputError(f"{where} has an invalid pixel size {px} x {py} m")
    if window is None:
        row0, col0, nrows, ncols = 0, 0, src.height, src.width
    else:
        if len(window) != 4:
            raise InputError(f"{where}: window must be [row0, col0, rows, cols], got {list(window)!r}")
        row0, col0, nrows, ncols = (_dem_int(where, n, v) for n, v in
                                    zip(("row0", "col0", "rows", "cols"), window, strict=True))
        if nrows < 1 or ncols < 1:
            raise InputError(f"{where}: window must have at least one row and one column, got {nrows}x{ncols}")
        if row0 < 0 or col0 < 0 or row0 + nrows > src.height or col0 + ncols > src.width:
            raise InputError(f"{where}: window [{row0}, {col0}, {nrows}, {ncols}] lies outside the raster "
                             f"of {src.height} rows x {src.width} cols")
    coarse = max(px, py)
    cs = coarse if cell_size_m is None else float(cell_size_m)
    if not (math.isfinite(cs) and cs > 0):
        raise InputError(f"{where}: cell size must be a positive number of metres, got {cell_size_m!r}")
    if cs < coarse * (1 - 1e-9):
        raise InputError(f"{where}: cell size {cs:g} m is finer than the DEM's {px:g} x {py:g} m pixels; "
                         f"cells must be at least the coarser pixel side, {coarse:g} m (no upsampling)")
    out_rows = math.floor(nrows * py / cs + 1e-9)
    out_cols = math.floor(ncols * px / cs + 1e-9)
    if out_rows < 1 or out_cols < 1:
        raise InputError(f"{where}: window of {nrows}x{ncols} pixels ({nrows * py:g} x {ncols * px:g} m) "
                         f"is smaller than one {cs:g} m cell")
    check_grid_size(out_rows, out_cols)
    wy = _overlap_weights(out_rows, cs / py)
    wx = _overlap_weights(out_cols, cs / px)
    need_rows, need_cols = wy.shape[1], wx.shape[1]
    nodata = src.nodata
    flags = src.mask_flag_enums[0]
    use_mask = mask_flags.per_dataset in flags or mask_flags.alpha in flags
    scale = float(src.scales[0]) if src.scales else 1.0
    offset = float(src.offsets[0]) if src.offsets else 0.0
    total = np.zeros((out_rows, out_cols))
    weight = np.zeros((out_rows, out_cols))
    missing = np.zeros((out_rows, out_cols))
    strip = max(1, DEM_STRIP_PIXELS // need_cols)
    for r in range(0, need_rows, strip):
        n = min(strip, need_rows - r)
        win = window_cls(col0, row0 + r, need_cols, n)
        raw = src.read(1, window=win)
        bad = np.zeros(raw.shape, dtype=bool)
        if nodata is not None and not math.isnan(nodata):
            bad |= raw == np.asarray(nodata).astype(raw.dtype)
        if use_mask:
            bad |= src.read_masks(1, window=win) == 0
        z = raw.astype(float) * scale + offset
        bad |= ~np.isfinite(z) | (z <= DEM_NULL_BELOW)
        z[bad] = 0.0
        rows_w = wy[:, r:r + n]
        total += rows_w @ (wx @ z.T).T
        weight += rows_w @ (wx @ (~bad).T.astype(float)).T
        missing += rows_w @ (wx @ bad.T.astype(float)).T
    unknown = missing > 0
    if unknown.all():
        raise InputError(f"{where}: every cell of the window [{row0}, {col0}, {nrows}, {ncols}] has no data")
    elev = np.where(unknown, 0.0, total / np.where(weight > 0, weight, 1.0))
    if unknown.any():
        from scipy import ndimage

        _, (ir, ic) = ndimage.distance_transform_edt(unknown, return_indices=True)
        elev = elev[ir, ic]
        log.warning("%s: %d of %d cells (%.1f %%) have no data; they are unknown and impassable",
                    where, int(unknown.sum()), unknown.size, 100.0 * unknown.mean())
    if t.e < 0:  # north-up: the file's first line is the north edge, the grid's row 0 is south
        elev, unknown = elev[::-1], unknown[::-1]
    return Dem(np.ascontiguousarray(elev), np.ascontiguousarray(unknown), cs, (px, py),
               (row0, col0, need_rows, need_cols))
