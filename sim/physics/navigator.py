"""Onboard sensing and replanning during an episode: the rover sees what the map missed and plans again.

A :class:`Navigator` rides along the control loop of :func:`sim.physics.episode.simulate` in a
ground-truth world. At the sensor's rate (simulated time) it casts a scan from the mast
(:func:`sim.world.sensing.scan`, a ray march over the truth's own height grid and rock ellipsoids,
the primitives MuJoCo collides with) and folds the hits into the rover's belief
(:class:`sim.world.belief.BeliefMap`: a cell is blocked when it holds a step taller than the
drivable limit or a slope beyond the rover's, seen free otherwise; unseen cells keep the orbital
map's values; the step threshold has a margin, :data:`BELIEF_STEP_MARGIN`). When a cell of the
remaining path becomes blocked in the belief (:func:`planner.replan.remaining_blocked`), or (for the
energy-aware planners) the remaining path's predicted energy on the belief moves by more than
``cost_change`` and :data:`MIN_COST_CHANGE_J` (:func:`planner.replan.cost_changed`), the rover stops and
replans from its current cell on the belief (:class:`planner.replan.Replanner`: D* Lite for
``astar``, the paper's rules re-run for ``astar-norm`` / ``astar-po``, the front recomputed for
``pareto`` with the least-predicted-energy path taken every time) and follows the new path. A
replan that finds no path ends the drive with outcome ``blocked`` and the planner's reason.

A rover that gets stuck (no progress for the episode's stuck window) backs up and replans with the
cell it could not enter marked blocked (:meth:`Navigator.recover`), at most ``max_recoveries`` times.

With ``replan=False`` the rover still senses (the belief is recorded) but drives its first plan
blind. Nothing here draws random numbers: the same world, plan and settings give the same drive.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.grid import world_to_cell
from planner.replan import DEFAULT_COST_CHANGE, Replanner, cost_changed, path_energy_j, remaining_blocked
from sim.world.belief import BeliefMap
from sim.world.sensing import RangeSensor, scan

if TYPE_CHECKING:
    from planner.scenarios import Scenario
    from sim.world.truth import GroundTruth

#: Most sensor hits kept per scan for the recording (evenly subsampled).
HITS_PER_SCAN_KEPT = 120
#: The belief blocks a cell whose measured step exceeds the drivable limit times this margin. The
#: step estimate carries the sub-cell roughness and the drivable rocks just under the limit; at a
#: margin of 1.0, 5 of the 6 cells blocked near the start of ``paper-sim:3`` (world seed 0) held no
#: hazard (measured steps 0.100-0.113 m against a 0.1 m limit) and walled the rover in.
BELIEF_STEP_MARGIN = 1.15
#: Hits a cell needs before the belief decides it (a far cell glimpsed by two or three rays flips
#: between blocked and free as the rover approaches, and each flip was a replan).
BELIEF_MIN_HITS = 8
#: A cost change triggers a replan only above this many joules as well as above ``cost_change``
#: (small energies on gentle terrain move by a quarter with a few centimetres of DEM error).
MIN_COST_CHANGE_J = 100.0


@dataclass(frozen=True)
class NavigationConfig:
    """Sensing and replanning settings of an episode.

    Attributes
    ----------
    algorithm
        The planner that replans (``astar``, ``astar-norm``, ``astar-po`` or ``pareto``).
    options
        Its search options (e.g. pareto objectives).
    replan
        Replan when the belief invalidates the path (``False``: sense but drive blind).
    sensor
        The mast range sensor (field of view, range, rate).
    cost_change
        Relative change of the remaining path's predicted energy that triggers a replan.
    max_replans
        At most this many replans per drive (then the rover drives its last plan blind).
    max_recoveries
        At most this many stuck recoveries (back up, mark the cell ahead blocked, replan).
    """

    algorithm: str
    options: Mapping[str, Any] = field(default_factory=dict)
    replan: bool = True
    sensor: RangeSensor = field(default_factory=RangeSensor)
    cost_change: float = DEFAULT_COST_CHANGE
    max_replans: int = 100
    max_recoveries: int = 3


@dataclass(frozen=True)
class Replan:
    """What a replan decided: a new path (``cells``) or the end of the drive (``reason``)."""

    cells: np.ndarray | None
    reason: str = ""


class Navigator:
    """Sensing, belief and replanning of one drive (see the module docstring).

    Parameters
    ----------
    scenario
        The orbital map (what the planner knows at the start).
    truth
        The ground truth the rover drives and senses.
    cells
        The path the drive starts on.
    config
        Settings.
    """

    def __init__(self, scenario: Scenario, truth: GroundTruth, cells: np.ndarray, config: NavigationConfig) -> None:
        self.scenario = scenario
        self.truth = truth
        self.config = config
        self.belief = BeliefMap.from_scenario(scenario, step_limit_m=BELIEF_STEP_MARGIN * truth.step_limit_m,
                                              min_hits=BELIEF_MIN_HITS)
        self.cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        self.plans: list[dict[str, Any]] = [{"time_s": 0.0, "cells": self.cells.tolist()}]
        self.replans = 0
        self.replan_time_s = 0.0
        self.events: list[dict[str, Any]] = []  # belief changes and replans over time, for the recording
        self.scans = 0
        self._next_s = 0.0
        self._period_s = 1.0 / config.sensor.rate_hz
        self._replanner: Replanner | None = None
        if config.replan:
            self._replanner = Replanner(scenario, config.algorithm, **dict(config.options))
            self._replanner.initial()  # primes D* Lite on the orbital map
        self._plan_elevation = self.belief.elevation_m.copy()  # what the current plan was made on

    def due(self, time_s: float) -> bool:
        """Whether a scan is due at simulated time ``time_s``."""
        return time_s + 1e-9 >= self._next_s

    def sense(self, time_s: float, xy: np.ndarray, yaw_rad: float, rotation: np.ndarray, seg: int) -> Replan | None:
        """Scan, update the belief and replan if the remaining path is no longer good.

        Parameters
        ----------
        time_s
            Simulated time.
        xy, yaw_rad, rotation
            The rover's position, heading and body-to-world rotation.
        seg
            The follower's current segment (the remaining path is ``cells[seg:]``).

        Returns
        -------
        Replan or None
            ``None`` when the drive goes on along the same path.
        """
        self._next_s = time_s + self._period_s
        self.scans += 1
        result = scan(self.truth, xy, yaw_rad, sensor=self.config.sensor, attitude=rotation)
        update = self.belief.integrate(result)
        hits = result.points[result.hit]
        if len(hits) > HITS_PER_SCAN_KEPT:
            hits = hits[:: int(np.ceil(len(hits) / HITS_PER_SCAN_KEPT))]
        self.events.append({"time_s": time_s, "kind": "scan", "hits": hits,
                            "blocked": np.asarray(update.newly_blocked), "freed": np.asarray(update.newly_freed),
                            "seen": np.asarray(update.newly_seen)})
        if self._replanner is None or self.replans >= self.config.max_replans:
            return None
        remaining = self.cells[max(0, int(seg)):]
        cell = self._cell(xy)
        mask = self.belief.blocked.copy()
        mask[cell] = False  # the rover is standing on it: whatever the belief says, it can leave it
        mask[tuple(remaining[0])] = False  # nor is the segment it is on blocked behind it
        if not remaining_blocked(remaining, mask) and not self._cost_moved(remaining, update):
            return None
        return self._replan(time_s, cell, mask)

    def recover(self, time_s: float, xy: np.ndarray, seg: int) -> Replan | None:
        """The rover is stuck: mark the path's next cell blocked in the belief and replan around it.

        Returns ``None`` when there is nothing to mark (the next cell is the goal or the rover's own).
        """
        if self._replanner is None:
            return None
        cell = self._cell(xy)
        ahead = tuple(int(v) for v in self.cells[min(max(0, int(seg)) + 1, len(self.cells) - 1)])
        if ahead == cell or ahead == tuple(self.scenario.goal):
            return None
        self.belief.blocked[ahead] = True
        self.events.append({"time_s": time_s, "kind": "stuck", "cell": list(ahead)})
        mask = self.belief.blocked.copy()
        mask[cell] = False
        return self._replan(time_s, cell, mask)

    def _cell(self, xy: np.ndarray) -> tuple[int, int]:
        """The cell the rover stands on."""
        r, c = world_to_cell(np.asarray(xy, dtype=float), self.scenario.costmap.cell_size_m)
        return int(r), int(c)

    def _replan(self, time_s: float, cell: tuple[int, int], mask: np.ndarray) -> Replan:
        """Replan from ``cell`` on the belief ``mask`` (the rover's cell already cleared)."""
        assert self._replanner is not None
        t0 = time.perf_counter()
        res = self._replanner.replan(cell, mask, self.belief.elevation_m)
        self.replan_time_s += time.perf_counter() - t0
        self.replans += 1
        if not res.found:
            self.events.append({"time_s": time_s, "kind": "blocked", "reason": res.reason})
            return Replan(None, res.reason)
        self.cells = np.asarray(res.cells, dtype=np.int64)
        self._plan_elevation = self.belief.elevation_m.copy()
        self.plans.append({"time_s": time_s, "cells": self.cells.tolist(), "from": list(cell)})
        self.events.append({"time_s": time_s, "kind": "replan", "index": self.replans, "cells": self.cells})
        return Replan(self.cells)

    def _cost_moved(self, remaining: np.ndarray, update: Any) -> bool:
        """Whether the remaining path's predicted energy on the belief moved by more than ``cost_change``
        and :data:`MIN_COST_CHANGE_J` (never for ``astar``, whose cost is length alone)."""
        if self.config.algorithm == "astar" or not len(update.updated):
            return False
        return cost_changed(remaining, self.belief.elevation_m, self._energy(remaining), self.scenario,
                            threshold=self.config.cost_change, min_change_j=MIN_COST_CHANGE_J)

    def _energy(self, cells: np.ndarray) -> float:
        """Predicted energy of (part of) the current plan on the elevation it was planned on."""
        sc = self.scenario
        return path_energy_j(cells, self._plan_elevation, sc.costmap.cell_size_m, sc.rover, sc.gravity_mps2)

    def summary(self, executed_cells: np.ndarray) -> dict[str, Any]:
        """The episode's ``rover.run/1`` fields for sensing and replanning."""
        return {
            "replan": self.config.replan,
            "replans": self.replans,
            "replan_time_s": self.replan_time_s,
            "scans": self.scans,
            "cells_sensed": int(np.count_nonzero(self.belief.seen)),
            "cells_blocked": int(np.count_nonzero(self.belief.seen & self.belief.blocked)),
            "executed_cells": np.asarray(executed_cells, dtype=np.int64).tolist(),
            "plans": self.plans,
        }
