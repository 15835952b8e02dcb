"""DEM files (GeoTIFF, PDS3 ``.IMG`` as HiRISE DTMs are distributed) through rasterio (extra ``dem``):
a window of the file, resampled to square cells, its no-data cells marked."""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.costmap import check_grid_size
from planner.errors import InputError, require_file

log = logging.getLogger(__name__)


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
    path = require_file(path, "DEM file")
    where = f"DEM file {path}"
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
