"""The problem and result types every search shares: a prepared scenario in, paths out.

This module sits below the searches (``astar``, ``astar_po``, ``mosearch``) and the dispatcher
(``plan``), so that a search never imports the dispatcher.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.objectives import MoveTables, PathMetrics, move_tables
from planner.scenarios import Scenario


@dataclass(frozen=True, eq=False)
class SearchProblem:
    """A scenario prepared for search: the successor table and per-move cost tables."""

    scenario: Scenario
    tables: MoveTables
    corner_cutting: bool

    @property
    def width(self) -> int:
        """Grid width (columns); flat index = row * width + col."""
        return self.scenario.costmap.shape[1]

    @property
    def start_index(self) -> int:
        """Flat index of the start cell."""
        return self.scenario.costmap.flat(self.scenario.start)

    @property
    def goal_index(self) -> int:
        """Flat index of the goal cell."""
        return self.scenario.costmap.flat(self.scenario.goal)

    def cells(self, flat_path: np.ndarray) -> np.ndarray:
        """``(N, 2)`` cells of a path given as flat indices."""
        flat_path = np.asarray(flat_path, dtype=np.int64)
        return np.stack([flat_path // self.width, flat_path % self.width], axis=1)


@dataclass(frozen=True)
class SearchOutput:
    """What a search returns: paths as ``(N, 2)`` cell arrays (empty when none was found)."""

    paths: list[np.ndarray]
    expansions: int
    time_s: float
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PlanResult:
    """Result of one algorithm on one scenario.

    ``paths`` holds one path for the single-path algorithms, the front for ``pareto``;
    ``extra`` holds algorithm-specific JSON-ready data (e.g. the Pareto objectives). When
    ``extra`` names ``objectives`` and gives one ``front_objectives`` vector per path, each path's
    dict gains an ``objectives`` object (``{"length": ..., "energy": ...}``).
    """

    algorithm: str
    found: bool
    expansions: int
    time_s: float
    paths: tuple[PathMetrics, ...]
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the ``results[]`` entry of ``rover.plan/1``)."""
        out: dict[str, Any] = {
            "algorithm": self.algorithm,
            "found": self.found,
            "expansions": self.expansions,
            "time_s": self.time_s,
            "paths": [p.to_dict() for p in self.paths],
        }
        out.update(self.extra)
        names, vectors = self.extra.get("objectives"), self.extra.get("front_objectives")
        if names and vectors is not None and len(vectors) == len(self.paths):
            for path, vec in zip(out["paths"], vectors, strict=True):
                path["objectives"] = dict(zip(names, vec, strict=True))
        return out


def prepare(scenario: Scenario, corner_cutting: bool = False) -> SearchProblem:
    """Build the successor and cost tables of a scenario once, for any number of searches."""
    tables = move_tables(scenario.costmap, scenario.rover, scenario.sun, scenario.gravity_mps2,
                         corner_cutting)
    return SearchProblem(scenario, tables, corner_cutting)
