"""Hostile planner input (issue 11, items 5-7 and 14): every case is a one-line InputError, early."""

from __future__ import annotations

import io
import json
import time
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

from planner.costmap import MAX_ABS_ELEVATION_M, MAX_CELL_SIZE_M, Costmap
from planner.errors import InputError
from planner.rover import RoverParams
from planner.scenarios import from_arrays, load_scenario


def refused(spec: str, message: str) -> str:
    with pytest.raises(InputError) as err:
        load_scenario(spec)
    text = str(err.value)
    assert message in text, text
    assert "\n" not in text
    return text


def toml(tmp_path: Path, body: str, name: str = "s.toml") -> str:
    path = tmp_path / name
    path.write_text(body)
    return str(path)


def npz(tmp_path: Path, name: str = "m.npz", **members: object) -> Path:
    base: dict[str, object] = {"occupancy": np.zeros((4, 5), dtype=bool), "elevation": np.zeros((4, 5))}
    base.update(members)
    path = tmp_path / name
    np.savez(path, **{k: v for k, v in base.items() if v is not None})
    return path


# -- item 5: huge finite values ------------------------------------------------------------------

def test_huge_relief_in_a_paper_sim_file(tmp_path: Path) -> None:
    refused(toml(tmp_path, 'generator = "paper-sim"\nrelief_m = 1.7e308\n'),
            "relief must be a positive number of metres up to 100000, got 1.7e+308")
    refused(toml(tmp_path, 'generator = "mars"\nrelief_m = 1e6\nrows = 10\ncols = 10\n'),
            "relief must be a positive number of metres up to 100000")


@pytest.mark.parametrize("value", [1.7e308, -1.7e308])
def test_huge_elevation_without_slope_limit(tmp_path: Path, value: float) -> None:
    elev = np.zeros((4, 5))
    elev[2, 3] = value
    npz(tmp_path, elevation=elev)
    refused(toml(tmp_path, 'map = "m.npz"\nslope_limit = false\n'),
            f"elevation {value:g} m at cell (2, 3) is beyond +-100000 m")


def test_huge_cell_size(tmp_path: Path) -> None:
    npz(tmp_path)
    refused(toml(tmp_path, 'map = "m.npz"\ncell_size_m = 1e307\nslope_limit = false\n'),
            "cell size 1e+307 m is outside [0.001, 100000] m")
    refused(str(npz(tmp_path, "big.npz", cell_size_m=1e307)), "cell size 1e+307 m is outside")
    refused(str(npz(tmp_path, "tiny.npz", cell_size_m=1e-300)), "cell size 1e-300 m is outside")
    refused(toml(tmp_path, 'generator = "mars"\ncell_size_m = 1e307\nrows = 10\ncols = 10\n'),
            "cell size 1e+307 m is outside")


def test_huge_per_move_energy(tmp_path: Path) -> None:
    npz(tmp_path)
    refused(toml(tmp_path, 'map = "m.npz"\n[rover]\nmass_kg = 1e300\n'),
            "one move may cost 1.95e+300 J, above the bound of 1e+12 J (mass 1e+300 kg")
    refused(toml(tmp_path, 'map = "m.npz"\ngravity_mps2 = 1e300\n'), "one move may cost")
    refused(toml(tmp_path, 'map = "m.npz"\n[rover]\nturn_energy_j_per_rad = 1e300\n'), "turn 1e+300 J/rad")


def test_values_at_the_bounds_plan_to_finite_json() -> None:
    """At the stated bounds every derived number stays finite: the result prints as strict JSON."""
    from planner.plan import plan

    rng = np.random.default_rng(0)
    elev = rng.uniform(-MAX_ABS_ELEVATION_M, MAX_ABS_ELEVATION_M, (6, 7))
    sc = from_arrays("bounds", np.zeros((6, 7), dtype=bool), elev, MAX_CELL_SIZE_M, slope_limit=False)
    for algorithm in ("astar", "pareto"):
        res = plan(sc, algorithm)
        assert res.found
        json.dumps(res.to_dict(), allow_nan=False)
    tiny = from_arrays("tiny", np.zeros((6, 7), dtype=bool), elev, 1e-3, slope_limit=False,
                       rover=RoverParams(mass_kg=1.0))
    json.dumps(plan(tiny, "astar").to_dict(), allow_nan=False)


# -- item 6: mistyped .npz members ----------------------------------------------------------------

@pytest.mark.parametrize(("members", "message"), [
    ({"cell_size_m": np.array(1 + 2j)}, "'cell_size_m' must hold real numbers (not booleans), got dtype complex128"),
    ({"cell_size_m": np.array("1.0")}, "'cell_size_m' must hold real numbers (not booleans), got dtype <U3"),
    ({"cell_size_m": np.array(True)}, "'cell_size_m' must hold real numbers (not booleans), got dtype bool"),
    ({"cell_size_m": np.array([1.0, 2.0])}, "'cell_size_m' must be a single number, got an array of shape (2,)"),
    ({"cell_size_m": np.array(np.nan)}, "cell size must be a positive number of metres, got nan (member"),
    ({"cell_size_m": np.array(-1.0)}, "cell size must be a positive number of metres, got -1.0 (member"),
    ({"start": np.array([0.7, 0.9])}, "'start' must hold whole numbers, got 0.7 at index (0,)"),
    ({"goal": np.array([3.0, np.inf])}, "'goal' must hold whole numbers, got inf at index (1,)"),
    ({"start": np.array([0, 1, 2])}, "'start' must be two numbers (row, col), got an array of shape (3,)"),
    ({"start": np.array(["0", "1"])}, "'start' must hold real numbers (not booleans), got dtype <U1"),
    ({"start": np.array([1e300, 0.0])}, "'start' holds a value too large for a grid index"),
    ({"occupancy": np.where(np.eye(4, 5) > 0, np.nan, 0.0)},
     "'occupancy' must hold whole numbers, got nan at index (0, 0) (4 such value(s))"),
    ({"occupancy": np.full((4, 5), 0.5)}, "'occupancy' must hold whole numbers, got 0.5"),
    ({"occupancy": np.zeros((4, 5), dtype=complex)},
     "'occupancy' must hold booleans or real numbers, got dtype complex128"),
    ({"elevation": np.zeros((4, 5), dtype="U2")}, "'elevation' must hold booleans or real numbers, got dtype <U2"),
    ({"elevation": np.zeros((4, 5), dtype=[("a", "f8")])}, "'elevation' must hold booleans or real numbers"),
    ({"elevation": np.zeros((4, 5), dtype=object)}, "'elevation' holds Python objects"),
])
def test_mistyped_npz_members(tmp_path: Path, members: dict, message: str) -> None:
    path = npz(tmp_path, **members)
    refused(str(path), message)
    refused(toml(tmp_path, 'map = "m.npz"\n'), message)  # the same through a scenario file


def test_whole_valued_floats_are_accepted(tmp_path: Path) -> None:
    occ = np.zeros((4, 5))
    occ[1, 1] = 1.0
    path = npz(tmp_path, occupancy=occ, start=np.array([0.0, 0.0]), goal=np.array([[3, 4]]),
               cell_size_m=np.array([2]))
    sc = load_scenario(str(path))
    assert sc.start == (0, 0) and sc.goal == (3, 4) and sc.costmap.cell_size_m == 2.0
    assert sc.costmap.obstacle.sum() == 1


def test_nan_obstacle_through_the_api() -> None:
    occ = np.zeros((3, 3))
    occ[1, 1] = np.nan
    with pytest.raises(InputError, match=r"obstacle has 1 NaN value\(s\), first at cell \(1, 1\)"):
        Costmap(1.0, occ, np.zeros((3, 3)))
    with pytest.raises(InputError, match="obstacle must hold booleans or real numbers, got dtype complex128"):
        Costmap(1.0, np.zeros((3, 3), dtype=complex), np.zeros((3, 3)))
    with pytest.raises(InputError, match="cell size must be a positive number"):
        Costmap(1 + 0j, np.zeros((3, 3)), np.zeros((3, 3)))  # type: ignore[arg-type]


# -- item 7: headers checked before reading --------------------------------------------------------

def npy_bytes_claiming(shape: tuple[int, ...], dtype: str, payload: bytes) -> bytes:
    """An .npy member whose header claims ``shape`` but which carries only ``payload``."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": dtype, "fortran_order": False, "shape": shape})
    return buf.getvalue() + payload


def lying_npz(path: Path, member: str, shape: tuple[int, ...], dtype: str = "<f8") -> Path:
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, arr in (("occupancy", np.zeros((4, 5), dtype=bool)), ("elevation", np.zeros((4, 5)))):
            if name != member:
                buf = io.BytesIO()
                np.save(buf, arr)
                zf.writestr(f"{name}.npy", buf.getvalue())
        # 4 MB of zeros deflate to a few kB; the header claims far more
        zf.writestr(f"{member}.npy", npy_bytes_claiming(shape, dtype, b"\0" * (4 << 20)))
    return path


@pytest.mark.parametrize(("member", "shape", "message"), [
    ("cell_size_m", (1 << 29,), "'cell_size_m' must be a single number, got an array of shape (536870912,)"),
    ("start", (1 << 29,), "'start' must be two numbers (row, col), got an array of shape (536870912,)"),
    ("goal", (2, 1 << 28), "'goal' must be two numbers (row, col)"),
    ("elevation", (1 << 16, 1 << 15), "grid of 65536x32768 cells is too large to plan in memory"),
    ("occupancy", (1 << 20, 1 << 20), "grid of 1048576x1048576 cells is too large to plan in memory"),
    ("elevation", (4, 5, 1 << 27), "elevation must be a 2-D array, got shape (4, 5, 134217728)"),
])
def test_member_claiming_gigabytes_is_refused_from_its_header(tmp_path: Path, member: str,
                                                              shape: tuple[int, ...], message: str) -> None:
    path = lying_npz(tmp_path / "lying.npz", member, shape)
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        refused(str(path), message)
        elapsed = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert elapsed < 2.0 and peak < 64 << 20


def test_both_layers_claiming_a_huge_grid(tmp_path: Path) -> None:
    path = tmp_path / "huge.npz"
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in ("occupancy", "elevation"):
            zf.writestr(f"{name}.npy", npy_bytes_claiming((1 << 18, 1 << 18), "<f8", b"\0" * 1024))
    refused(str(path), "grid of 262144x262144 cells is too large to plan in memory")


def test_unknown_member_is_never_read(tmp_path: Path) -> None:
    path = npz(tmp_path)
    with zipfile.ZipFile(path, "a") as zf:
        zf.writestr("notes.npy", npy_bytes_claiming((1 << 40,), "<f8", b""))
    sc = load_scenario(str(path))
    assert sc.costmap.shape == (4, 5)


# -- item 14: generator keys that do not apply -----------------------------------------------------

@pytest.mark.parametrize(("body", "message"), [
    ('generator = "paper-sim"\nrows = 50\n',
     "'rows' does not apply to generator 'paper-sim' (its grid is fixed at 18x20 cells of 1 m"),
    ('generator = "paper-sim"\ncols = 50\n', "'cols' does not apply to generator 'paper-sim'"),
    ('generator = "paper-sim"\ncell_size_m = 2.0\n', "'cell_size_m' does not apply to generator 'paper-sim'"),
    ('generator = "paper-sim"\nslope_limit = true\n', "'slope_limit' does not apply to generator 'paper-sim'"),
    ('generator = "mars"\nindex = 3\n', "'index' does not apply to generator 'mars'"),
    ('generator = "mars"\nslope_limit = false\n',
     "'slope_limit' does not apply to generator 'mars' (it always applies the rover's slope limit)"),
    ('generator = "mars"\nwindow = [0, 0, 2, 2]\n', "'window' does not apply to generator 'mars'"),
    ('map = "m.npz"\nrows = 4\n', "'rows' does not apply to a 'map' scenario"),
    ('map = "m.npz"\nrelief_m = 4.0\n', "'relief_m' does not apply to a 'map' scenario"),
    ('generator = "moon"\n', "unknown generator 'moon'"),
])
def test_keys_that_do_not_apply_are_refused(tmp_path: Path, body: str, message: str) -> None:
    npz(tmp_path)
    refused(toml(tmp_path, body), message)


def test_keys_that_apply_still_work(tmp_path: Path) -> None:
    sc = load_scenario(toml(tmp_path, 'generator = "paper-sim"\nindex = 12\nrelief_m = 2.0\n'))
    assert sc.costmap.shape == (18, 20) and sc.costmap.relief_m == pytest.approx(2.0)
    sc = load_scenario(toml(tmp_path, 'generator = "mars"\nrows = 30\ncols = 40\ncell_size_m = 2.0\nrelief_m = 5.0\n'))
    assert sc.costmap.shape == (30, 40) and sc.costmap.cell_size_m == 2.0
