"""Building blocks of :mod:`planner.replan`: the belief problem, the pareto choice rules, the triggers.

* :class:`ReplanResult`, the frozen result of a plan or replan.
* :class:`BeliefBuilder` turns a belief (a blocked mask and an elevation) into a
  :class:`planner.problem.SearchProblem` from a given start cell. Passability is the belief mask
  alone (``passable = ~blocked``): the orbital slope limit is *not* re-applied, so a cell the
  sensor has seen free stays free, and the caller puts slope-blocked cells into ``blocked``
  itself. The per-move cost tables depend only on the elevation (and the rover, sun, gravity),
  never on which cells are blocked, so they are built once per distinct elevation on the
  all-passable graph and reused; only the successor table (``succ``) is rebuilt from the mask.
  On every move the new graph allows, the reused tables hold exactly the numbers
  :func:`planner.problem.prepare` computes for the rebuilt scenario (same formula, same target
  cell); the tests check that the searches return the same paths.
* :func:`choose_min_energy` and :func:`choose_nearest`: the two ``choice`` rules for ``pareto``.
* :func:`remaining_blocked`, :func:`path_energy_j` and :func:`cost_changed`: the replanning
  trigger.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.costmap import Costmap
from planner.errors import FrontTooLarge, InputError
from planner.grid import neighbour_table
from planner.objectives import MoveTables, PathMetrics, move_tables, moves_energy
from planner.plan import plan
from planner.problem import PlanResult, SearchProblem
from planner.rover import RoverParams
from planner.scenarios import Scenario

#: Default relative change of the remaining path's predicted energy that triggers a replan.
DEFAULT_COST_CHANGE = 0.25

#: The pareto choice rules (see :mod:`planner.replan`).
CHOICES = ("min-energy", "nearest")

#: ``reason`` of a result whose goal cannot be reached from a free current cell.
UNREACHABLE = "goal unreachable on the belief map"


def check_mask(name: str, mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """A read-only boolean copy of an ``(H, W)`` mask; ``InputError`` on a wrong shape or dtype."""
    arr = np.asarray(mask)
    if arr.shape != tuple(shape):
        raise InputError(f"{name} must have the grid's shape {tuple(shape)}, got {arr.shape}")
    if arr.dtype.kind not in "biu":
        raise InputError(f"{name} must hold booleans, got dtype {arr.dtype}")
    out = arr.astype(bool)  # a copy: the caller may keep editing its own array
    out.setflags(write=False)
    return out


def check_elevation(elevation_m: np.ndarray | None, default: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The belief elevation (``default`` when ``None``) as a read-only float copy of the grid's shape."""
    if elevation_m is None:
        return default
    arr = np.asarray(elevation_m)
    if arr.shape != tuple(shape):
        raise InputError(f"elevation_m must have the grid's shape {tuple(shape)}, got {arr.shape}")
    if arr.dtype.kind not in "biuf":
        raise InputError(f"elevation_m must hold real numbers, got dtype {arr.dtype}")
    out = arr.astype(float)
    out.setflags(write=False)
    return out


def blocked_reason(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> str:
    """Why no path can exist before any search (``""`` when the endpoints are free)."""
    if blocked[start]:
        return f"current cell ({start[0]}, {start[1]}) is blocked on the belief map"
    if blocked[goal]:
        return f"goal ({goal[0]}, {goal[1]}) is blocked on the belief map"
    return ""


class BeliefBuilder:
    """Search problems on belief maps of one orbital scenario, with the cost tables cached.

    Parameters
    ----------
    scenario
        The orbital scenario (rover, sun, gravity, goal, cell size and default elevation).
    corner_cutting
        Allow a diagonal move past a blocked side cell.
    cache
        Reuse the cost tables while the elevation stays the same (``False`` rebuilds them with
        :func:`planner.problem.prepare` every time; for tests and measurements).

    Attributes
    ----------
    builds
        How many times cost tables were built (cache misses).
    """

    def __init__(self, scenario: Scenario, corner_cutting: bool = False, cache: bool = True) -> None:
        self.scenario = scenario
        self.corner_cutting = bool(corner_cutting)
        self.cache = bool(cache)
        self.builds = 0
        self._elevation: np.ndarray | None = None
        self._tables: MoveTables | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(rows, cols)``."""
        return self.scenario.costmap.shape

    def costmap(self, blocked: np.ndarray, elevation_m: np.ndarray) -> Costmap:
        """The belief costmap: obstacles = ``blocked``, no slope limit (the mask is the passability)."""
        return Costmap(self.scenario.costmap.cell_size_m, blocked, elevation_m, max_slope_deg=None)

    def problem(self, blocked: np.ndarray, elevation_m: np.ndarray, start: tuple[int, int]) -> SearchProblem:
        """The belief problem from ``start`` (both endpoints must be free in ``blocked``)."""
        cm = self.costmap(blocked, elevation_m)
        sc = dataclasses.replace(self.scenario, costmap=cm, start=start)
        if not self.cache:
            from planner.problem import prepare

            self.builds += 1
            return prepare(sc, self.corner_cutting)
        base = self._base_tables(cm)
        succ = neighbour_table(cm.passable, self.corner_cutting)
        succ.setflags(write=False)
        tables = dataclasses.replace(base, succ=succ)
        return SearchProblem(sc, tables, self.corner_cutting)

    def _base_tables(self, cm: Costmap) -> MoveTables:
        """Cost tables of every in-grid move for the elevation of ``cm`` (cached)."""
        if self._tables is not None and self._elevation is not None \
                and np.array_equal(self._elevation, cm.elevation_m):
            return self._tables
        sc = self.scenario
        free = Costmap(cm.cell_size_m, np.zeros(cm.shape, dtype=bool), cm.elevation_m, max_slope_deg=None)
        self._tables = move_tables(free, sc.rover, sc.sun, sc.gravity_mps2, corner_cutting=True)
        self._elevation = cm.elevation_m
        self.builds += 1
        return self._tables


# ------------------------------------------------------------------------------ results

@dataclass(frozen=True, eq=False)
class ReplanResult:
    """One plan or replan.

    Attributes
    ----------
    algorithm
        The algorithm's name.
    cells
        ``(n, 2)`` int64 path from the current cell to the goal (``(0, 2)`` when not found; read-only).
    found
        Whether a path exists on the map planned on.
    reason
        Why not (``""`` when found): a blocked current cell or goal, :data:`UNREACHABLE`, or the
        pareto memory bound's message.
    expansions
        Expansions of this search (D* Lite: vertices expanded by this repair).
    time_s
        Wall time of the search (D* Lite: updates and repair).
    build_time_s
        Wall time spent building the belief problem (0 for D* Lite and the initial plan).
    metrics
        Predicted metrics of ``cells`` on the map planned on (``None`` when not found).
    front_size
        pareto: number of paths on the recomputed front (0 for the other algorithms).
    chosen_index
        pareto: index of ``cells`` in the front (``None`` otherwise).
    objectives
        pareto: the objective names.
    front
        pareto: metrics of every front path, in the front's order.
    front_objectives
        pareto: ``(front_size, len(objectives))`` objective vectors of the front (read-only).
    """

    algorithm: str
    cells: np.ndarray
    found: bool
    reason: str
    expansions: int
    time_s: float
    build_time_s: float = 0.0
    metrics: PathMetrics | None = None
    front_size: int = 0
    chosen_index: int | None = None
    objectives: tuple[str, ...] = ()
    front: tuple[PathMetrics, ...] = ()
    front_objectives: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def __post_init__(self) -> None:
        for name in ("cells", "front_objectives"):
            arr = np.array(getattr(self, name), dtype=np.int64 if name == "cells" else float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (cells as ``[[r, c], ...]``)."""
        return {
            "algorithm": self.algorithm, "found": self.found, "reason": self.reason,
            "cells": self.cells.tolist(), "expansions": self.expansions, "time_s": self.time_s,
            "build_time_s": self.build_time_s,
            "metrics": None if self.metrics is None else self.metrics.to_dict(),
            "front_size": self.front_size, "chosen_index": self.chosen_index,
            "objectives": list(self.objectives), "front_objectives": self.front_objectives.tolist(),
        }


def not_found_result(algorithm: str, reason: str, expansions: int = 0, time_s: float = 0.0,
               build_time_s: float = 0.0) -> ReplanResult:
    return ReplanResult(algorithm, np.zeros((0, 2), np.int64), False, reason, expansions, time_s, build_time_s)


def result_from_plan(pr: PlanResult, chosen: int, build_time_s: float) -> ReplanResult:
    """A found :class:`PlanResult` as a result, path ``chosen`` of its paths."""
    m = pr.paths[chosen]
    if pr.algorithm != "pareto":
        return ReplanResult(pr.algorithm, np.array(m.cells, np.int64), True, "", pr.expansions, pr.time_s,
                            build_time_s, m)
    return ReplanResult(pr.algorithm, np.array(m.cells, np.int64), True, "", pr.expansions, pr.time_s,
                        build_time_s, m, len(pr.paths), chosen, tuple(pr.extra["objectives"]), pr.paths,
                        np.array(pr.extra["front_objectives"], dtype=float))


def search_or_reason(problem: SearchProblem, algorithm: str, options: dict[str, Any]) -> tuple[PlanResult | None, str]:
    """``plan()`` with the two ways of not finding a path turned into a reason."""
    try:
        pr = plan(problem, algorithm, **options)
    except FrontTooLarge as exc:
        return None, str(exc)
    return (pr, "") if pr.found else (None, UNREACHABLE)


# ------------------------------------------------------------------------------ choice rules


def choose_min_energy(metrics: Sequence[PathMetrics]) -> int:
    """Index of the path with the least predicted ``energy_j`` (turns included); ties: lowest index."""
    if not metrics:
        raise InputError("no path to choose from")
    return int(np.argmin([m.energy_j for m in metrics]))


def choose_nearest(front: np.ndarray, anchor: np.ndarray, ranges: np.ndarray) -> int:
    """Index of the front vector nearest ``anchor`` in objective space scaled by ``ranges``.

    Parameters
    ----------
    front
        ``(m, d)`` objective vectors of the candidate paths (same order as the paths).
    anchor
        ``(d,)`` objective vector to stay near.
    ranges
        ``(d,)`` scale of each objective (a zero range counts as 1).

    Returns
    -------
    int
        The argmin of the Euclidean distance of ``(front - anchor) / ranges``; ties: lowest index.
    """
    front = np.asarray(front, dtype=float).reshape(len(front), -1)
    if not len(front):
        raise InputError("no path to choose from")
    scale = np.where(np.asarray(ranges, dtype=float) > 0, ranges, 1.0)
    dist = np.linalg.norm((front - np.asarray(anchor, dtype=float)) / scale, axis=1)
    return int(np.argmin(dist))


# ------------------------------------------------------------------------------ triggers


def remaining_blocked(cells_remaining: np.ndarray, blocked: np.ndarray, corner_cutting: bool = False) -> bool:
    """Whether the rest of a path is no longer drivable on the belief.

    True when a cell of ``cells_remaining`` is blocked or, under the corner rule (the default,
    ``corner_cutting=False``), when a diagonal move of it passes a blocked side cell: either makes
    the move impossible in the planner's graph.

    Parameters
    ----------
    cells_remaining
        ``(n, 2)`` cells still to drive (the rover's current cell first, or not: both work).
    blocked
        ``(H, W)`` boolean belief mask.
    corner_cutting
        The planner's corner option.
    """
    cells = np.asarray(cells_remaining, dtype=np.int64).reshape(-1, 2)
    blocked = np.asarray(blocked, dtype=bool)
    if not len(cells):
        return False
    if blocked[cells[:, 0], cells[:, 1]].any():
        return True
    if corner_cutting or len(cells) < 2:
        return False
    a, b = cells[:-1], cells[1:]
    diag = (a[:, 0] != b[:, 0]) & (a[:, 1] != b[:, 1])
    a, b = a[diag], b[diag]
    return bool(blocked[b[:, 0], a[:, 1]].any() or blocked[a[:, 0], b[:, 1]].any())


def path_energy_j(cells: np.ndarray, elevation_m: np.ndarray, cell_size_m: float, rover: RoverParams,
                  gravity_mps2: float) -> float:
    """Predicted energy of a cell path on an elevation (moves plus turns), as
    :func:`planner.objectives.path_metrics` gives it, without building a costmap."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(cells) < 2:
        return 0.0
    return float(np.sum(moves_energy(cells, elevation_m, cell_size_m, rover, gravity_mps2)[3]))


def cost_changed(
    cells_remaining: np.ndarray, elevation_m: np.ndarray, reference_energy_j: float, scenario: Scenario,
    threshold: float = DEFAULT_COST_CHANGE, min_change_j: float = 0.0,
) -> bool:
    """Whether the remaining path's predicted energy on the belief left the band around the reference.

    Parameters
    ----------
    cells_remaining
        ``(n, 2)`` cells still to drive, the rover's cell first.
    elevation_m
        ``(H, W)`` belief elevation.
    reference_energy_j
        The same cells' predicted energy when they were planned (e.g. on the orbital map).
    scenario
        Supplies the rover, gravity and cell size.
    threshold
        Relative change that counts (default 0.25: more than 25 % up or down).
    min_change_j
        Absolute change that must be passed as well (small energies on gentle terrain move by a
        quarter with centimetres of elevation error).

    Returns
    -------
    bool
        ``|E_belief - E_ref| > max(threshold * |E_ref|, min_change_j)`` (with ``E_ref = 0`` and no
        ``min_change_j``: any positive change).
    """
    if not (np.isfinite(threshold) and threshold >= 0):
        raise InputError(f"threshold must be a non-negative number, got {threshold!r}")
    shape = scenario.costmap.shape
    if np.shape(elevation_m) != shape:
        raise InputError(f"elevation_m must have the grid's shape {shape}, got {np.shape(elevation_m)}")
    energy = path_energy_j(cells_remaining, elevation_m, scenario.costmap.cell_size_m, scenario.rover,
                           scenario.gravity_mps2)
    return bool(abs(energy - reference_energy_j) > max(threshold * abs(reference_energy_j), min_change_j))
