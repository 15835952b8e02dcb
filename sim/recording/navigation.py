"""Sensing and replanning in a recording, over ``sim_time``: the rover's belief (``world/belief/<episode>``:
cells seen blocked in red, seen free in green, as they become known), the sensor's hits
(``world/sensor/<episode>``, subsampled per scan), each replanned path
(``world/plan/<algorithm>/<k>/replan/<n>``, appearing when it was made) and the replans, stuck
recoveries and a blocked end as ``events``."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from planner.grid import cell_to_world
from sim.recording.series import TIMELINE
from sim.recording.world import PLAN_LIFT_M, algorithm_colour, lighter

if TYPE_CHECKING:
    from collections.abc import Sequence

    import rerun as rr

    from planner.scenarios import Scenario
    from sim.physics.trace import EpisodeTrace

BLOCKED_RGB = (220, 40, 40)
FREE_RGB = (60, 190, 90)
HITS_RGB = (250, 250, 120)


def log_navigation(rec: rr.RecordingStream, scenario: Scenario, algorithms: Sequence[str], name: str,
                   trace: EpisodeTrace) -> None:
    """Log an episode's navigator timeline (nothing for an episode without one)."""
    if not trace.timeline:
        return
    import rerun as rr

    cm = scenario.costmap
    s = cm.cell_size_m
    seen = np.zeros(cm.shape, dtype=bool)
    blocked = ~np.asarray(cm.passable, dtype=bool)
    rgb = algorithm_colour(trace.algorithm, algorithms)

    def points(cells: np.ndarray) -> np.ndarray:
        xy = cell_to_world(cells, s).reshape(-1, 2)
        return np.column_stack([xy, cm.elevation_m[cells[:, 0], cells[:, 1]] + 2 * PLAN_LIFT_M])

    for event in trace.timeline:
        rec.set_time(TIMELINE, duration=float(event["time_s"]))
        kind = event["kind"]
        if kind == "scan":
            if len(event["hits"]):
                rec.log(f"world/sensor/{name}", rr.Points3D(event["hits"], radii=0.03, colors=[HITS_RGB]))
            changed = len(event["seen"]) or len(event["blocked"]) or len(event["freed"])
            for key, value in (("seen", True), ("blocked", True), ("freed", False)):
                cells = np.asarray(event[key], dtype=np.int64).reshape(-1, 2)
                if key == "seen":
                    seen[cells[:, 0], cells[:, 1]] = True
                else:
                    blocked[cells[:, 0], cells[:, 1]] = value
            if changed:
                parts = (("blocked", seen & blocked, BLOCKED_RGB), ("free", seen & ~blocked, FREE_RGB))
                for part, mask, colour in parts:
                    cells = np.argwhere(mask)
                    rec.log(f"world/belief/{name}/{part}", rr.Points3D(points(cells), radii=0.25 * s, colors=[colour]))
        elif kind == "replan":
            cells = np.asarray(event["cells"], dtype=np.int64).reshape(-1, 2)
            rec.log(f"world/plan/{trace.algorithm}/{trace.path_index}/replan/{event['index']}", rr.LineStrips3D(
                [points(cells)], radii=0.03 * s, colors=[lighter(rgb, 0.35)],
                labels=[f"{name} replan {event['index']} at {event['time_s']:.0f} s"], show_labels=False))
            rec.log("events", rr.TextLog(f"{name}: replan {event['index']} at {event['time_s']:.1f} s "
                                         f"({len(cells)} cells to go)", level=rr.TextLogLevel.INFO))
        elif kind == "stuck":
            rec.log("events", rr.TextLog(f"{name}: stuck at {event['time_s']:.1f} s: backing up, cell "
                                         f"{tuple(event['cell'])} marked blocked", level=rr.TextLogLevel.WARN))
        elif kind == "blocked":
            rec.log("events", rr.TextLog(f"{name}: blocked at {event['time_s']:.1f} s: {event['reason']}",
                                         level=rr.TextLogLevel.WARN))
    rec.reset_time()
