"""Real DEM files through rasterio: GeoTIFF and PDS3 .IMG (as HiRISE DTMs), windows, resampling, nodata."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from planner.dem import load_dem
from planner.errors import InputError
from planner.scenarios import load_scenario

rasterio = pytest.importorskip("rasterio")
from affine import Affine  # noqa: E402

#: HiRISE DTM NULL (DESIGN.md section 7), the float32 0xFF7FFFFB.
HIRISE_NULL = -3.4028226550889045e38


def write_geotiff(path: Path, elev: np.ndarray, px: float, py: float, nodata: float | None = -9999.0,
                  crs: str | None = "EPSG:32633") -> Path:
    """A north-up single-band float32 GeoTIFF with pixels ``px`` x ``py`` metres."""
    with rasterio.open(path, "w", driver="GTiff", width=elev.shape[1], height=elev.shape[0], count=1,
                       dtype="float32", crs=crs, transform=Affine(px, 0.0, 500000.0, 0.0, -py, 4000000.0),
                       nodata=nodata) as dst:
        dst.write(elev.astype(np.float32), 1)
    return path


def pds3_label(rows: int, cols: int, scale_m: float, image_pointer: str, record_bytes: int,
               label_records: int) -> str:
    """A minimal PDS3 label laid out as HiRISE DTM labels are (equirectangular Mars projection)."""
    return f"""PDS_VERSION_ID = PDS3
RECORD_TYPE = FIXED_LENGTH
RECORD_BYTES = {record_bytes}
FILE_RECORDS = {rows + label_records}
LABEL_RECORDS = {label_records}
^IMAGE = {image_pointer}
OBJECT = IMAGE_MAP_PROJECTION
  MAP_PROJECTION_TYPE = "EQUIRECTANGULAR"
  A_AXIS_RADIUS = 3396.19 <KM>
  B_AXIS_RADIUS = 3396.19 <KM>
  C_AXIS_RADIUS = 3396.19 <KM>
  COORDINATE_SYSTEM_NAME = PLANETOCENTRIC
  POSITIVE_LONGITUDE_DIRECTION = EAST
  CENTER_LATITUDE = 0.0 <DEG>
  CENTER_LONGITUDE = 180.0 <DEG>
  LINE_FIRST_PIXEL = 1
  LINE_LAST_PIXEL = {rows}
  SAMPLE_FIRST_PIXEL = 1
  SAMPLE_LAST_PIXEL = {cols}
  MAP_PROJECTION_ROTATION = 0.0 <DEG>
  MAP_RESOLUTION = {3396190.0 * np.pi / 180.0 / scale_m:.5f} <PIX/DEG>
  MAP_SCALE = {scale_m} <METERS/PIXEL>
  LINE_PROJECTION_OFFSET = 1000.5 <PIXEL>
  SAMPLE_PROJECTION_OFFSET = -2000.5 <PIXEL>
END_OBJECT = IMAGE_MAP_PROJECTION
OBJECT = IMAGE
  LINES = {rows}
  LINE_SAMPLES = {cols}
  BANDS = 1
  OFFSET = 0.0
  SCALING_FACTOR = 1.0
  SAMPLE_TYPE = PC_REAL
  SAMPLE_BITS = 32
  VALID_MINIMUM = -8000.0
  VALID_MAXIMUM = 30000.0
  MISSING_CONSTANT = 16#FF7FFFFB#
  UNIT = METER
END_OBJECT = IMAGE
END
"""


def write_pds3(path: Path, elev: np.ndarray, scale_m: float = 1.0, attached: bool = True) -> Path:
    """A PDS3 DTM: little-endian float32 posts, NULL = HiRISE NULL; attached label or detached ``.LBL``.

    Returns the file to open (the ``.IMG`` with an attached label, else the ``.LBL``).
    """
    rows, cols = elev.shape
    data = elev.astype("<f4")
    record_bytes = cols * 4
    if not attached:
        img = path.with_suffix(".IMG")
        data.tofile(img)
        lbl = path.with_suffix(".LBL")
        lbl.write_text(pds3_label(rows, cols, scale_m, f'"{img.name}"', record_bytes, 0))
        return lbl
    records = 1
    while len(pds3_label(rows, cols, scale_m, str(records + 1), record_bytes, records)) > records * record_bytes:
        records += 1
    text = pds3_label(rows, cols, scale_m, str(records + 1), record_bytes, records).encode("ascii")
    path.write_bytes(text.ljust(records * record_bytes, b" ") + data.tobytes())
    return path


def ridge_with_holes(rows: int = 12, cols: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A gentle plane with a band of no-data across the middle, open only at the right edge."""
    yy, xx = np.mgrid[0:rows, 0:cols].astype(float)
    elev = -4000.0 + 0.05 * xx + 0.02 * yy  # Mars heights are below the datum
    hole = np.zeros((rows, cols), dtype=bool)
    hole[rows // 2, : cols - 3] = True
    return elev, hole


def test_geotiff_nodata_and_non_square_pixels(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    elev, hole = ridge_with_holes()
    elev[hole] = -9999.0
    tif = write_geotiff(tmp_path / "dem.tif", elev, px=1.0, py=2.0)
    with caplog.at_level(logging.WARNING, logger="planner.dem"):
        dem = load_dem(tif)
    # 1 m x 2 m pixels -> square 2 m cells by averaging pairs of columns: 12 x 8 cells
    assert dem.cell_size_m == 2.0 and dem.pixel_size_m == (1.0, 2.0)
    assert dem.elevation_m.shape == (12, 8)
    # north-up file: grid row 0 is the file's last line
    file_row = 11
    expect = (elev[file_row, 0] + elev[file_row, 1]) / 2
    assert dem.elevation_m[0, 0] == pytest.approx(expect, abs=1e-3)
    # the hole is file row 6 = grid row 5; columns 0..12 (pixels) -> cells 0..6 touch it
    assert dem.nodata_cells == 7 and dem.nodata[5, :7].all() and not dem.nodata[5, 7]
    assert np.isfinite(dem.elevation_m).all() and (dem.elevation_m > -4001).all()  # filled, not -9999
    assert "7 of 96 cells" in caplog.text and "no data" in caplog.text


def test_resampling_is_the_area_mean(tmp_path: Path) -> None:
    elev = np.arange(36, dtype=float).reshape(6, 6)
    tif = write_geotiff(tmp_path / "dem.tif", elev, px=1.0, py=1.0, nodata=None)
    dem = load_dem(tif, cell_size_m=3.0)
    assert dem.elevation_m.shape == (2, 2)
    # grid row 0 = file rows 3..5 (south)
    assert dem.elevation_m[0, 0] == pytest.approx(elev[3:6, 0:3].mean())
    assert dem.elevation_m[1, 1] == pytest.approx(elev[0:3, 3:6].mean())
    # a cell of 2.5 pixels: a partial edge strip narrower than a cell is dropped, fractions weighted
    dem = load_dem(tif, cell_size_m=2.5)
    assert dem.elevation_m.shape == (2, 2)
    w = np.array([1, 1, 0.5])
    top_left = (w[:, None] * w[None, :] * elev[0:3, 0:3]).sum() / (w[:, None] * w[None, :]).sum()
    assert dem.elevation_m[1, 0] == pytest.approx(top_left)


def test_window_reads_only_its_pixels(tmp_path: Path) -> None:
    elev = np.arange(200, dtype=float).reshape(10, 20)
    tif = write_geotiff(tmp_path / "dem.tif", elev, px=1.0, py=1.0, nodata=None)
    dem = load_dem(tif, window=(2, 5, 3, 4))
    assert dem.window == (2, 5, 3, 4)
    assert np.array_equal(dem.elevation_m, elev[2:5, 5:9][::-1])


@pytest.mark.parametrize("attached", [True, False])
def test_pds3_img_read_by_gdal(tmp_path: Path, attached: bool) -> None:
    elev, hole = ridge_with_holes()
    elev[hole] = HIRISE_NULL
    f = write_pds3(tmp_path / "DTEEC_TEST.IMG", elev, scale_m=1.0, attached=attached)
    with rasterio.open(f) as src:
        assert src.driver == "PDS"
        assert src.shape == elev.shape and src.dtypes[0] == "float32"
        assert src.nodata == pytest.approx(HIRISE_NULL)
        assert src.res == (1.0, 1.0) and src.transform.e < 0
    dem = load_dem(f)
    assert dem.elevation_m.shape == elev.shape and dem.cell_size_m == 1.0
    assert np.array_equal(dem.nodata, hole[::-1])
    assert np.allclose(dem.elevation_m[~dem.nodata], elev[::-1][~hole[::-1]], atol=1e-3)


def test_undeclared_hirise_null_is_still_nodata(tmp_path: Path) -> None:
    elev, hole = ridge_with_holes()
    elev[hole] = HIRISE_NULL
    tif = write_geotiff(tmp_path / "dem.tif", elev, px=1.0, py=1.0, nodata=None)
    assert load_dem(tif).nodata_cells == int(hole.sum())


def write_scenario(tmp_path: Path, body: str) -> str:
    path = tmp_path / "scenario.toml"
    path.write_text(body)
    return str(path)


def assert_path_avoids(sc, result) -> None:  # noqa: ANN001
    from planner.grid import NEIGHBOUR_OFFSETS

    assert result.found
    cells = np.asarray(result.paths[0].cells)
    assert tuple(cells[0]) == sc.start and tuple(cells[-1]) == sc.goal
    assert not sc.costmap.obstacle[cells[:, 0], cells[:, 1]].any()
    steps = {tuple(int(v) for v in d) for d in np.diff(cells, axis=0)}
    assert steps <= {tuple(int(v) for v in d) for d in NEIGHBOUR_OFFSETS}


@pytest.mark.parametrize("kind", ["geotiff", "pds3"])
def test_plan_on_a_dem_scenario_avoids_nodata(tmp_path: Path, kind: str) -> None:
    from planner.plan import plan

    elev, hole = ridge_with_holes(12, 16)
    if kind == "geotiff":
        elev[hole] = -9999.0
        write_geotiff(tmp_path / "dem.tif", elev, px=1.0, py=1.0)
        dem_line = 'dem = "dem.tif"'
    else:
        elev[hole] = HIRISE_NULL
        write_pds3(tmp_path / "DTEEC.IMG", elev)
        dem_line = '[dem]\npath = "DTEEC.IMG"\nwindow = [0, 0, 12, 16]'
    # start south of the no-data band, goal north of it: the straight line crosses the band
    spec = write_scenario(tmp_path, f'name = "dem-test"\nstart = [0, 2]\ngoal = [11, 2]\n{dem_line}\n')
    sc = load_scenario(spec)
    assert sc.name == "dem-test" and sc.nodata_cells == int(hole.sum())
    assert sc.costmap.obstacle.sum() == int(hole.sum())
    res = plan(sc, "astar")
    assert_path_avoids(sc, res)
    cells = np.asarray(res.paths[0].cells)
    assert cells[:, 1].max() >= 13  # went round the band's open end


def test_dem_scenario_window_and_cell_size(tmp_path: Path) -> None:
    elev = np.tile(np.linspace(0.0, 3.0, 40), (30, 1))
    write_geotiff(tmp_path / "dem.tif", elev, px=1.0, py=1.0, nodata=None)
    spec = write_scenario(tmp_path, 'dem = "dem.tif"\nwindow = [5, 10, 20, 24]\ncell_size_m = 4.0\n')
    sc = load_scenario(spec)
    assert sc.costmap.shape == (5, 6) and sc.costmap.cell_size_m == 4.0 and sc.nodata_cells == 0
    spec = write_scenario(tmp_path, '[dem]\npath = "dem.tif"\ncell_size_m = 2.0\n')
    assert load_scenario(spec).costmap.shape == (15, 20)


@pytest.mark.parametrize(("body", "message"), [
    ('dem = "dem.tif"\nwindow = [0, 0, 50, 5]\n', "lies outside the raster of 12 rows x 16 cols"),
    ('dem = "dem.tif"\nwindow = [-1, 0, 2, 2]\n', "lies outside the raster"),
    ('dem = "dem.tif"\nwindow = [0, 0, 0, 5]\n', "at least one row and one column"),
    ('dem = "dem.tif"\nwindow = [0, 0, 5]\n', "'window' must be [row0, col0, rows, cols]"),
    ('dem = "dem.tif"\nwindow = [0, 0.5, 5, 5]\n', "'window' must be [row0, col0, rows, cols]"),
    ('dem = "dem.tif"\ncell_size_m = 0.5\n', "finer than the DEM's 1 x 1 m pixels"),
    ('dem = "dem.tif"\ncell_size_m = 20.0\n', "smaller than one 20 m cell"),
    ('dem = 3\n', "'dem' must be a file name or a [dem] table"),
    ('[dem]\npath = "dem.tif"\ncell_size_m = 2.0\n', None),
    ('cell_size_m = 2.0\n[dem]\npath = "dem.tif"\ncell_size_m = 2.0\n', "given both at the top level and in [dem]"),
    ('[dem]\nwindow = [0, 0, 2, 2]\n', "[dem] needs a 'path'"),
    ('[dem]\npath = "dem.tif"\nbands = 2\n', "unknown key(s) in [dem]: bands"),
    ('dem = "missing.tif"\n', "does not exist"),
    ('dem = "junk.tif"\n', "cannot be read as a DEM"),
    ('dem = "dem.tif"\nrelief_m = 3.0\n', "'relief_m' does not apply to a 'dem' scenario"),
    ('dem = "dem.tif"\nstart = [6, 0]\n', "start (6, 0) is on a DEM cell with no data"),
    ('dem = "dem.tif"\nmap = "m.npz"\n', "give one of 'map', 'dem' or 'generator'"),
])
def test_bad_dem_scenarios(tmp_path: Path, body: str, message: str | None) -> None:
    elev, hole = ridge_with_holes()
    elev[::-1][hole] = -9999.0  # the band at grid row 6
    write_geotiff(tmp_path / "dem.tif", elev, px=1.0, py=1.0)
    (tmp_path / "junk.tif").write_bytes(b"not a raster at all" * 10)
    spec = write_scenario(tmp_path, body)
    if message is None:
        load_scenario(spec)
        return
    with pytest.raises(InputError) as err:
        load_scenario(spec)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_dem_all_nodata_is_refused(tmp_path: Path) -> None:
    tif = write_geotiff(tmp_path / "dem.tif", np.full((4, 5), -9999.0), px=1.0, py=1.0)
    with pytest.raises(InputError, match="every cell of the window .* has no data"):
        load_dem(tif)


def test_dem_in_degrees_or_without_georeferencing_is_refused(tmp_path: Path) -> None:
    tif = write_geotiff(tmp_path / "geo.tif", np.zeros((4, 5)), px=0.01, py=0.01, crs="EPSG:4326")
    with pytest.raises(InputError, match="pixels in degrees"):
        load_dem(tif)
    plain = tmp_path / "plain.tif"
    with (pytest.warns(rasterio.errors.NotGeoreferencedWarning),
          rasterio.open(plain, "w", driver="GTiff", width=5, height=4, count=1, dtype="float32") as dst):
        dst.write(np.zeros((4, 5), dtype=np.float32), 1)
    with pytest.raises(InputError, match="no georeferencing"):
        load_dem(plain)


def test_dem_pixels_in_feet_become_metres(tmp_path: Path) -> None:
    # NAD83 / Texas Central (ftUS)
    tif = write_geotiff(tmp_path / "ft.tif", np.zeros((4, 6)), px=10.0, py=10.0, nodata=None, crs="EPSG:2277")
    dem = load_dem(tif)
    assert dem.cell_size_m == pytest.approx(10.0 * 1200.0 / 3937.0)
