"""Grid cells, neighbour offsets, the corner rule and the one cell <-> world conversion.

Coordinate convention (written once, here, and used everywhere):

* A grid cell is ``(row, col)`` with integer indices; arrays are indexed ``a[row, col]``.
* The world frame is East-North-Up in metres: ``x`` grows with ``col``, ``y`` grows with ``row``,
  ``z`` is up. Cell ``(r, c)`` covers ``[c*s, (c+1)*s] x [r*s, (r+1)*s]`` and its centre is at
  ``x = (c + 0.5) * s, y = (r + 0.5) * s`` where ``s`` is the cell size in metres.
  Row 0 is therefore the southern (-y) edge, which is also MuJoCo's heightfield row order.
* A heading is measured counter-clockwise from +x (east), in radians, as ``atan2(dy, dx)``.
* Sun azimuth is the compass convention: clockwise from north (+y), in degrees.

Neighbour order (documented so that ties break the same way on every run): the 8 offsets are
generated in row-major order of ``(drow, dcol)`` over ``{-1, 0, 1}^2`` without ``(0, 0)``::

    k : 0        1       2       3       4       5       6       7
        (-1,-1)  (-1,0)  (-1,1)  (0,-1)  (0,1)   (1,-1)  (1,0)   (1,1)

Every search generates successors in this order and every heading-dependent layer (the solar
layers) is indexed by this ``k``.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from planner.errors import InputError

#: The 8 neighbour offsets ``(drow, dcol)``, generated in row-major order (see module docstring).
NEIGHBOUR_OFFSETS: np.ndarray = np.array(
    [d for d in itertools.product((-1, 0, 1), repeat=2) if d != (0, 0)], dtype=np.int64
)
NEIGHBOUR_OFFSETS.setflags(write=False)

#: Horizontal length of each neighbour move in cells (1 straight, sqrt(2) diagonal).
STEP_FACTORS: np.ndarray = np.hypot(NEIGHBOUR_OFFSETS[:, 0], NEIGHBOUR_OFFSETS[:, 1])
STEP_FACTORS.setflags(write=False)

#: World heading (rad, CCW from +x) of each neighbour move.
HEADINGS_RAD: np.ndarray = np.arctan2(
    NEIGHBOUR_OFFSETS[:, 0].astype(float), NEIGHBOUR_OFFSETS[:, 1].astype(float)
)
HEADINGS_RAD.setflags(write=False)


def offset_index(drow: int, dcol: int) -> int:
    """Return the neighbour index ``k`` of the offset ``(drow, dcol)``.

    Raises
    ------
    ValueError
        If the offset is not one of the 8 unit moves.
    """
    for k, (dr, dc) in enumerate(NEIGHBOUR_OFFSETS):
        if dr == drow and dc == dcol:
            return k
    raise ValueError(f"({drow}, {dcol}) is not a unit grid move")


def cell_to_world(cells: np.ndarray, cell_size_m: float) -> np.ndarray:
    """Centre of each cell in world metres.

    Parameters
    ----------
    cells
        Integer array of shape ``(..., 2)`` holding ``(row, col)``.
    cell_size_m
        Cell edge length in metres.

    Returns
    -------
    numpy.ndarray
        Float array of shape ``(..., 2)`` holding ``(x, y)`` in metres.
    """
    cells = np.asarray(cells)
    rows = cells[..., 0].astype(float)
    cols = cells[..., 1].astype(float)
    return np.stack([(cols + 0.5) * cell_size_m, (rows + 0.5) * cell_size_m], axis=-1)


def world_to_cell(xy: np.ndarray, cell_size_m: float) -> np.ndarray:
    """The cell ``(row, col)`` that contains each world point ``(x, y)`` (inverse of
    :func:`cell_to_world` on cell centres)."""
    xy = np.asarray(xy, dtype=float)
    cols = np.floor(xy[..., 0] / cell_size_m).astype(np.int64)
    rows = np.floor(xy[..., 1] / cell_size_m).astype(np.int64)
    return np.stack([rows, cols], axis=-1)


def check_cell(name: str, cell: tuple[int, int], shape: tuple[int, int]) -> tuple[int, int]:
    """Validate that ``cell`` lies inside a grid of ``shape``; return it as a tuple of ints."""
    try:
        r, c = (int(v) for v in cell)
    except (TypeError, ValueError):
        raise InputError(f"{name} {cell!r} is not a (row, col) pair of integers") from None
    if not (0 <= r < shape[0] and 0 <= c < shape[1]):
        raise InputError(
            f"{name} ({r}, {c}) is outside the {shape[0]}x{shape[1]} grid "
            f"(rows 0..{shape[0] - 1}, cols 0..{shape[1] - 1})"
        )
    return (r, c)


def neighbour_table(passable: np.ndarray, corner_cutting: bool = False) -> np.ndarray:
    """Successor table of the 8-connected grid graph.

    ``table[i, k]`` is the flat index ``r * W + c`` of the cell reached from flat cell ``i`` by
    move ``k`` (see :data:`NEIGHBOUR_OFFSETS`), or ``-1`` when the move is not allowed: it leaves
    the grid, ends on an impassable cell, starts on an impassable cell, or is a diagonal whose
    side cells are not both passable (the corner rule; lifted by ``corner_cutting=True``).

    Parameters
    ----------
    passable
        Boolean ``(H, W)`` mask of traversable cells.
    corner_cutting
        Allow a diagonal move past a blocked side cell.

    Returns
    -------
    numpy.ndarray
        ``int32`` array of shape ``(H * W, 8)``.
    """
    passable = np.asarray(passable, dtype=bool)
    h, w = passable.shape
    padded = np.zeros((h + 2, w + 2), dtype=bool)
    padded[1:-1, 1:-1] = passable
    flat = np.arange(h * w, dtype=np.int64).reshape(h, w)
    table = np.full((h, w, 8), -1, dtype=np.int32)
    for k, (dr, dc) in enumerate(NEIGHBOUR_OFFSETS):
        ok = passable & padded[1 + dr : h + 1 + dr, 1 + dc : w + 1 + dc]
        if dr != 0 and dc != 0 and not corner_cutting:
            ok &= padded[1 + dr : h + 1 + dr, 1 : w + 1]  # side cell (r+dr, c)
            ok &= padded[1 : h + 1, 1 + dc : w + 1 + dc]  # side cell (r, c+dc)
        tgt = np.roll(np.roll(flat, -dr, axis=0), -dc, axis=1)
        table[..., k] = np.where(ok, tgt, -1)
    return table.reshape(h * w, 8)


def successor_mask(succ: np.ndarray) -> np.ndarray:
    """Per-cell move mask of a successor table: bit ``k`` of ``mask[i]`` is set where
    ``succ[i, k] >= 0`` (``uint8``, one per cell; what :mod:`planner.astar` tests per move)."""
    return np.packbits(np.asarray(succ) >= 0, axis=1, bitorder="little")[:, 0]


def move_mask(passable: np.ndarray, corner_cutting: bool = False) -> np.ndarray:
    """The :func:`successor_mask` of :func:`neighbour_table` (the grid's move rules)."""
    return successor_mask(neighbour_table(passable, corner_cutting))


def step_lengths_m(cell_size_m: float) -> np.ndarray:
    """Horizontal length in metres of each of the 8 moves (cell size, or sqrt(2) x cell size)."""
    return STEP_FACTORS * float(cell_size_m)


def octile_distance(dr: np.ndarray | int, dc: np.ndarray | int) -> np.ndarray | float:
    """Shortest 8-connected distance in cells on an empty grid (a consistent A* heuristic)."""
    adr = np.abs(dr)
    adc = np.abs(dc)
    return np.maximum(adr, adc) + (math.sqrt(2.0) - 1.0) * np.minimum(adr, adc)
