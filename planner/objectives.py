"""Per-move costs from the planner's rover physics, and the metrics of a whole path.

For a move from cell ``i`` to its neighbour ``j`` (heading ``k``, horizontal length ``d``,
height change ``dz = z_j - z_i``), with mass ``m``, gravity ``g``, rolling resistance ``crr``,
drive efficiency ``eta`` and regeneration efficiency ``eta_r``:

* ``length``  = ``d`` (metres; the paper's F1 term);
* ``energy``  = ``max(0, W) / eta`` with ``W = m g (crr d + dz)`` the wheel work against rolling
  resistance and gravity (``crr m g cos(theta)`` over the slope length ``d / cos(theta)`` is
  ``crr m g d``). When ``W < 0`` the wheels brake: no energy is spent, and ``eta_r * W`` (a
  negative number) is returned only when regeneration is switched on (``eta_r > 0``);
* ``turn``    = ``turn_energy_j_per_rad * |dpsi|`` for the heading change between two moves
  (none before the first move: the rover is placed facing it). It is part of a path's
  ``energy_j`` and of the ``energy`` *objective*, which therefore depends on the heading of
  arrival as well as on the move: :data:`HEADING_OBJECTIVES` names such objectives, and the
  searches minimise them over the heading lattice of :mod:`planner.lattice`
  (:attr:`MoveTables.turn_energy_j` holds the turn term by arrival heading and move);
* ``incidence`` = ``max(0, n_panel . s)`` for the rover standing on ``j`` facing heading ``k``:
  the body's forward axis is the heading projected on the terrain's tangent plane at ``j``, its
  up axis the terrain normal, and the panel normal is tilted towards the rear by the panel tilt;
* ``solar``   = ``(1 - incidence) * d`` (metres of misaligned driving; additive);
* ``climb``   = ``max(0, dz)`` (metres up).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.costmap import Costmap
from planner.errors import InputError
from planner.grid import HEADINGS_RAD, NEIGHBOUR_OFFSETS, neighbour_table, step_lengths_m
from planner.rover import RoverParams
from planner.sun import Sun

#: Objectives the multi-objective search can minimise, in the order they are documented above.
OBJECTIVE_NAMES: tuple[str, ...] = ("length", "energy", "solar", "climb")
#: Objectives whose move cost also depends on the heading of arrival (the turn into the move).
HEADING_OBJECTIVES: frozenset[str] = frozenset({"energy"})


def _incidence(normal: np.ndarray, psi: np.ndarray, rover: RoverParams, sun: Sun) -> np.ndarray:
    """Incidence for a rover on ground of unit ``normal`` (..., 3) facing world heading ``psi`` (...)."""
    h = np.stack([np.cos(psi), np.sin(psi), np.zeros_like(psi)], axis=-1)
    fwd = h - np.sum(normal * h, axis=-1, keepdims=True) * normal
    fwd /= np.linalg.norm(fwd, axis=-1, keepdims=True)
    tilt = np.radians(rover.panel_tilt_deg)
    panel = -np.sin(tilt) * fwd + np.cos(tilt) * normal
    return np.maximum(0.0, panel @ sun.direction)


def solar_layers(costmap: Costmap, rover: RoverParams, sun: Sun) -> np.ndarray:
    """Predicted panel incidence for a rover on each cell facing each of the 8 headings.

    Returns
    -------
    numpy.ndarray
        ``(8, H, W)`` array in [0, 1]; layer ``k`` is for heading ``HEADINGS_RAD[k]``.
    """
    return np.stack([_incidence(costmap.normal, np.full(costmap.shape, psi), rover, sun)
                     for psi in HEADINGS_RAD])


def incidence_of_attitude(rotation: np.ndarray, rover: RoverParams, sun: Sun) -> np.ndarray:
    """Panel incidence ``max(0, n . s)`` for body-to-world rotation matrices of shape ``(..., 3, 3)``."""
    n_world = np.asarray(rotation) @ rover.panel_normal_body
    return np.maximum(0.0, n_world @ sun.direction)


def move_energy_j(
    d_m: np.ndarray | float, dz_m: np.ndarray | float, rover: RoverParams, gravity_mps2: float
) -> np.ndarray:
    """Predicted electrical energy of moves of horizontal length ``d_m`` and height change ``dz_m``."""
    work = rover.mass_kg * gravity_mps2 * (rover.crr * np.asarray(d_m) + np.asarray(dz_m))
    energy = np.maximum(work, 0.0) / rover.drive_efficiency
    if rover.regen_efficiency > 0:
        energy = energy + np.minimum(work, 0.0) * rover.regen_efficiency
    return energy


def turn_energy_j(dpsi_rad: np.ndarray | float, rover: RoverParams) -> np.ndarray:
    """Predicted energy of heading changes ``dpsi_rad`` (any sign; wrapped to [-pi, pi])."""
    wrapped = (np.asarray(dpsi_rad) + np.pi) % (2 * np.pi) - np.pi
    return rover.turn_energy_j_per_rad * np.abs(wrapped)


@dataclass(frozen=True, eq=False)
class MoveTables:
    """Per-move cost tables of the grid graph, indexed ``[flat_cell, k]``.

    ``succ[i, k]`` is the successor's flat index or -1 (see :func:`planner.grid.neighbour_table`);
    the cost tables hold the cost of that move (undefined where ``succ`` is -1). ``energy`` is the
    move's own energy, without the turn into it; ``turn_energy_j[h, k]`` is the energy of turning
    from heading ``h`` (the previous move's ``k``) to heading ``k``: the energy *objective* of a
    move made on arrival heading ``h`` is ``energy[i, k] + turn_energy_j[h, k]``
    (see :meth:`turn_table`).
    """

    succ: np.ndarray
    length: np.ndarray
    energy: np.ndarray
    climb: np.ndarray
    incidence: np.ndarray | None
    solar: np.ndarray | None
    turn_energy_j: np.ndarray

    def objective(self, name: str) -> np.ndarray:
        """The ``(H*W, 8)`` cost table of one objective."""
        if name not in OBJECTIVE_NAMES:
            raise InputError(f"unknown objective {name!r} (choose from {', '.join(OBJECTIVE_NAMES)})")
        table = getattr(self, name)
        if table is None:
            raise InputError(f"objective {name!r} needs a sun, and this scenario has none")
        return table

    def turn_table(self, name: str) -> np.ndarray | None:
        """The ``(8, 8)`` heading-change term of objective ``name`` (arrival heading, move), or
        ``None`` when the objective does not depend on the heading of arrival (or the term is 0)."""
        self.objective(name)
        if name not in HEADING_OBJECTIVES or not self.turn_energy_j.any():
            return None
        return self.turn_energy_j


def turn_energy_table_j(rover: RoverParams) -> np.ndarray:
    """``(8, 8)`` energy of turning from heading ``h`` (row) to heading ``k`` (column) of the grid moves."""
    return np.asarray(turn_energy_j(HEADINGS_RAD[None, :] - HEADINGS_RAD[:, None], rover), dtype=float)


def move_tables(
    costmap: Costmap,
    rover: RoverParams,
    sun: Sun | None,
    gravity_mps2: float,
    corner_cutting: bool = False,
) -> MoveTables:
    """Build the successor table and every per-move cost table for one scenario."""
    h, w = costmap.shape
    succ = neighbour_table(costmap.passable, corner_cutting)
    z = costmap.elevation_m.ravel()
    tgt = np.where(succ >= 0, succ, np.arange(h * w)[:, None])
    dz = z[tgt] - z[:, None]
    d = np.broadcast_to(step_lengths_m(costmap.cell_size_m), (h * w, 8))
    length = np.ascontiguousarray(d, dtype=float)
    energy = move_energy_j(length, dz, rover, gravity_mps2)
    climb = np.maximum(dz, 0.0)
    incidence = solar = None
    if sun is not None:
        layers = solar_layers(costmap, rover, sun).reshape(8, h * w)
        incidence = layers[np.arange(8)[None, :], tgt]
        solar = (1.0 - incidence) * length
    turn = turn_energy_table_j(rover)
    for arr in (succ, length, energy, climb, incidence, solar, turn):
        if arr is not None:
            arr.setflags(write=False)
    return MoveTables(succ, length, energy, climb, incidence, solar, turn)


@dataclass(frozen=True)
class PathMetrics:
    """Metrics of one cell path (predicted by the planner's rover physics).

    ``solar_incidence`` is the length-weighted mean predicted incidence over the moves (``None``
    without a sun, or for a path of a single cell); ``mean_elevation`` is the mean normalised
    elevation of the path's cells (the paper's F2); ``length_m`` the sum of horizontal step lengths
    (F1); ``energy_j`` includes the turning term.
    """

    cells: tuple[tuple[int, int], ...]
    length_m: float
    steps: int
    mean_elevation: float
    solar_incidence: float | None
    energy_j: float
    climb_m: float
    max_slope_deg: float

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dict with ``cells`` as ``[[r, c], ...]``."""
        return {
            "cells": [list(c) for c in self.cells],
            "length_m": self.length_m,
            "steps": self.steps,
            "mean_elevation": self.mean_elevation,
            "solar_incidence": self.solar_incidence,
            "energy_j": self.energy_j,
            "climb_m": self.climb_m,
            "max_slope_deg": self.max_slope_deg,
        }


def path_moves(cells: np.ndarray) -> np.ndarray:
    """Neighbour index ``k`` of each move of a path; raises ``ValueError`` on a non-unit move."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    diffs = np.diff(cells, axis=0)
    if len(diffs) and (np.abs(diffs).max() > 1 or (np.abs(diffs).sum(axis=1) == 0).any()):
        raise ValueError("path has a move that is not between neighbouring cells")
    # Row-major order of (dr, dc) in {-1,0,1}^2 without (0,0): index 3*(dr+1)+(dc+1), minus one
    # past the centre.
    idx = 3 * (diffs[:, 0] + 1) + (diffs[:, 1] + 1)
    k = np.where(idx > 4, idx - 1, idx)
    if not (NEIGHBOUR_OFFSETS[k] == diffs).all():  # the index formula must match the generated order
        raise RuntimeError("neighbour index formula disagrees with NEIGHBOUR_OFFSETS")
    return k


@dataclass(frozen=True, eq=False)
class PathMoves:
    """The planner's prediction for each move of a path (length ``N - 1`` arrays for ``N`` cells).

    ``energy_j[i]`` is the energy of move ``i`` plus the turn into it (none before the first move);
    ``incidence[i]`` the panel incidence on arrival (``None`` without a sun).
    """

    k: np.ndarray
    length_m: np.ndarray
    dz_m: np.ndarray
    energy_j: np.ndarray
    incidence: np.ndarray | None


def moves_energy(
    cells: np.ndarray, elevation_m: np.ndarray, cell_size_m: float, rover: RoverParams, gravity_mps2: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Move indices, horizontal lengths, height changes and predicted energies (turns included) of a
    cell path on an elevation grid: the one per-move energy of a path, for any elevation."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    k = path_moves(cells)
    d = step_lengths_m(cell_size_m)[k]
    dz = np.diff(np.asarray(elevation_m, dtype=float)[cells[:, 0], cells[:, 1]])
    energy = move_energy_j(d, dz, rover, gravity_mps2)
    if len(k) > 1:
        energy = energy + np.concatenate([[0.0], turn_energy_j(np.diff(HEADINGS_RAD[k]), rover)])
    return k, d, dz, np.asarray(energy, dtype=float)


def path_moves_costs(
    cells: np.ndarray, costmap: Costmap, rover: RoverParams, sun: Sun | None, gravity_mps2: float
) -> PathMoves:
    """Per-move length, height change, energy (with turns) and incidence of a cell path."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    k, d, dz, energy = moves_energy(cells, costmap.elevation_m, costmap.cell_size_m, rover, gravity_mps2)
    incidence = None
    if sun is not None:  # only the cells the path arrives on, not the whole map's layers
        incidence = _incidence(costmap.normal[cells[1:, 0], cells[1:, 1]], HEADINGS_RAD[k], rover, sun)
    return PathMoves(k, d, dz, np.asarray(energy, dtype=float), incidence)


def path_metrics(
    cells: np.ndarray,
    costmap: Costmap,
    rover: RoverParams,
    sun: Sun | None,
    gravity_mps2: float,
) -> PathMetrics:
    """Recompute every metric of a cell path from the costmap and the rover physics."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    moves = path_moves_costs(cells, costmap, rover, sun, gravity_mps2)
    d = moves.length_m
    incidence: float | None = None
    if moves.incidence is not None and len(d):
        incidence = float(np.sum(moves.incidence * d) / np.sum(d))
    return PathMetrics(
        cells=tuple((int(r), int(c)) for r, c in cells),
        length_m=float(d.sum()),
        steps=int(len(d)),
        mean_elevation=float(costmap.elevation_norm[cells[:, 0], cells[:, 1]].mean()),
        solar_incidence=incidence,
        energy_j=float(moves.energy_j.sum()),
        climb_m=float(np.maximum(moves.dz_m, 0.0).sum()),
        max_slope_deg=float(costmap.slope_deg[cells[:, 0], cells[:, 1]].max()),
    )


def path_objective_moves(
    cells: np.ndarray, tables: MoveTables, name: str, width: int, turns: bool = True
) -> np.ndarray:
    """Cost of each move of a path in objective ``name``, with the turn into it when the objective
    depends on the heading (and ``turns``): the terms the searches add, value for value."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(cells) < 2:
        return np.zeros(0)
    k = path_moves(cells)
    src = cells[:-1, 0] * width + cells[:-1, 1]
    cost = tables.objective(name)[src, k]
    turn = tables.turn_table(name) if turns else None
    if turn is not None:  # the first move has no turn: + 0.0, as the lattice's start state adds
        cost = cost + np.concatenate([[0.0], turn[k[:-1], k[1:]]])
    return cost


def path_objectives(
    cells: np.ndarray, tables: MoveTables, names: Sequence[str], width: int, turns: bool = True
) -> np.ndarray:
    """Sum of each named objective along a path: the Pareto search's cost vector.

    Summed move by move in path order (``np.add.accumulate``), as the search adds them, so a
    path's vector here and in the search agree to the last bit. ``energy`` includes the turns
    (and so equals the path's ``energy_j`` metric up to summation order) unless ``turns`` is
    False (the move-only energy of a search without the heading lattice).
    """
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(cells) < 2:
        return np.zeros(len(names))
    return np.array([float(np.add.accumulate(path_objective_moves(cells, tables, n, width, turns))[-1])
                     for n in names])
