"""``.npz`` map files: ``occupancy``, ``elevation``, optional ``cell_size_m``, ``start``, ``goal``.

Never unpickled; every member's header is checked (shape, size, type) before anything is read.
"""

from __future__ import annotations

import logging
import math
import zipfile
from pathlib import Path

import numpy as np

from planner.costmap import check_layer_shapes
from planner.errors import InputError, require_file

log = logging.getLogger(__name__)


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
    path = require_file(path, "map file")
    where = f"map file {path}"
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
