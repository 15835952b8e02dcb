"""An episode in a recording: the rover's pose and shapes, its trajectory, its time series, its outcome."""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from sim.recording.world import algorithm_colour, lighter

if TYPE_CHECKING:
    import rerun as rr

    from planner.rover import RoverParams
    from planner.scenarios import Scenario
    from sim.physics.trace import EpisodeTrace

log = logging.getLogger(__name__)

#: The timeline of every time series (a duration, seconds since the episode start).
TIMELINE = "sim_time"

#: ``(quantity, series key in EpisodeTrace.series, sub-entity or "", legend name)``. The view's
#: title gives the quantity, unit and kinds, so a legend entry is the episode (an empty name), and
#: all planned curves share one entry, ``planned (light)``: the viewer merges entries of the same
#: name, which keeps the legends short. Every energy is named by what it is: ``planned`` (the
#: planner's prediction of the electrical energy) and ``electrical`` (simulated, drawn from the
#: battery) in ``plots/energy``, ``mechanical`` (simulated wheel work, motoring only) in
#: ``plots/mechanical_energy`` (no default view: the Energy view compares like with like).
PLANNED_LEGEND = "planned (light)"
_SERIES: tuple[tuple[str, str, str, str], ...] = (
    ("power", "wheel_power_w", "", ""),
    ("energy", "electrical_energy_j", "electrical", ""),
    ("energy", "planned_energy_j", "planned", PLANNED_LEGEND),
    ("mechanical_energy", "energy_j", "", ""),
    ("incidence", "incidence", "simulated", ""),
    ("incidence", "planned_incidence", "planned", PLANNED_LEGEND),
    ("speed", "speed_mps", "", ""),
    ("cross_track", "cross_track_m", "", ""),
)

#: Most points kept in a driven-trajectory line (longer episodes are subsampled for the line only).
_TRAJECTORY_MAX_POINTS = 5000


def episode_name(trace: EpisodeTrace) -> str:
    """Entity name of an episode: ``<algorithm>-<k>`` with ``k`` the path index."""
    return f"{trace.algorithm}-{trace.path_index}"


def event_text(name: str, trace: EpisodeTrace, planned_energy_j: float | None = None,
               same_as: Sequence[str] = ()) -> str:
    """The ``events`` line of an episode: outcome, distance, time and every energy by name."""
    text = f"{name}: {trace.outcome}" + (f" ({trace.reason})" if trace.reason else "")
    text += f", {trace.distance_m:.1f} m in {trace.duration_s:.1f} s; energy"
    if planned_energy_j is not None:
        text += f" planned {planned_energy_j:.0f} J,"
    text += f" electrical {trace.electrical_energy_j:.0f} J, mechanical {trace.energy_j:.0f} J"
    if same_as:
        text += f"; same path as {', '.join(same_as)}"
    return text


def log_episode(rec: rr.RecordingStream, scenario: Scenario, algorithms: Sequence[str], name: str,
                trace: EpisodeTrace, *, planned_energy_j: float | None = None,
                same_as: Sequence[str] = ()) -> None:
    """Log one simulated episode: the rover's pose, its trajectory and its time series.

    Parameters
    ----------
    name
        The episode's entity name (``<algorithm>-<k>``, see :func:`episode_name`).
    trace
        The episode; every series present must have one row per step (``time_s``). A series
        of another length is skipped with a warning rather than failing the run.
    planned_energy_j
        The planner's predicted (electrical) energy of the path, for the ``events`` line.
    same_as
        Episodes logged before that drove the same planned path: said in the legend, the rover's
        label and the ``events`` line (their curves coincide).
    """
    import rerun as rr

    rgb = algorithm_colour(trace.algorithm, algorithms)
    rover_path = f"world/rover/{name}"
    shown = f"{name} (same path as {', '.join(same_as)})" if same_as else name
    stagger = list(algorithms).index(trace.algorithm) if trace.algorithm in algorithms else len(algorithms)
    _log_rover_shapes(rec, scenario, rover_path, rgb, shown, stagger=stagger)

    series = trace.series
    steps = trace.steps
    if steps == 0:
        log.warning("episode %s has no recorded steps: only its outcome is logged", name)
    times = np.asarray(series.get("time_s", np.zeros(0)), dtype=np.float64)
    index_col = [rr.TimeColumn(TIMELINE, duration=times)]

    def rows(key: str, width: int | None = None) -> np.ndarray | None:
        value = series.get(key)
        if value is None or steps == 0:
            return None
        arr = np.asarray(value, dtype=np.float64)
        shape_ok = arr.shape == (steps,) if width is None else arr.shape == (steps, width)
        if not shape_ok:
            log.warning("episode %s: series %s has shape %s, expected %d rows: not logged",
                        name, key, arr.shape, steps)
            return None
        return arr

    position = rows("position_m", 3)
    quat = rows("quat_xyzw", 4)
    if position is not None:
        columns: dict[str, Any] = {"translation": position}
        if quat is not None:
            columns["quaternion"] = quat
        rec.send_columns(rover_path, indexes=index_col, columns=rr.Transform3D.columns(**columns))
        stride = max(1, math.ceil(len(position) / _TRAJECTORY_MAX_POINTS))
        line = position[::stride]
        if (len(position) - 1) % stride:
            line = np.vstack([line, position[-1:]])
        rec.log(f"world/trajectory/{name}", rr.LineStrips3D(
            [line], radii=rr.components.Radius.ui_points(1.2), colors=[lighter(rgb, 0.3)],
            labels=[f"{name}: {trace.outcome}"], show_labels=False), static=True)

    legend_name = f"{name} (= {', '.join(same_as)})" if same_as else name
    for quantity, key, sub, legend in _SERIES:
        values = rows(key)
        if values is None:
            continue
        entity = f"plots/{quantity}/{name}" + (f"/{sub}" if sub else "")
        planned = sub == "planned"
        colour = lighter(rgb, 0.55) if planned else rgb
        # a later episode on the same path is drawn thinner on top, so both colours show
        width = (1.5 if planned else 2.5) * (0.5 if same_as else 1.0)
        rec.log(entity, rr.SeriesLines(colors=[colour], widths=[width], names=[legend or legend_name]),
                static=True)
        rec.send_columns(entity, indexes=index_col, columns=rr.Scalars.columns(scalars=values))

    end_s = float(times[-1]) if steps else 0.0
    rec.set_time(TIMELINE, duration=end_s)
    level = rr.TextLogLevel.INFO if trace.outcome == "reached" else rr.TextLogLevel.WARN
    # one entity per episode: the Events view merges them in time order, whatever the order in
    # which the episodes finished
    rec.log(f"events/{name}", rr.TextLog(event_text(name, trace, planned_energy_j, same_as), level=level))
    rec.reset_time()


def _log_rover_shapes(rec: rr.RecordingStream, scenario: Scenario, rover_path: str, rgb: tuple[int, int, int],
                      label: str, show_label: bool = False, stagger: int = 0) -> None:
    """Body and panel in the algorithm's colour (the panel a darker shade), black wheels, and a
    marker: an arrow pointing down at the rover, 7 % of the map tall, with a dot of constant screen
    size at its head (a 0.5 m rover is a speck on a 100 m map) that carries the rover's name
    (shown on hover, or always with ``show_label``); after the first algorithm's, markers lean
    one of four ways, by ``stagger``, so that rovers on the same spot all show."""
    import rerun as rr

    p: RoverParams = scenario.rover
    cm = scenario.costmap
    span = max(cm.shape) * cm.cell_size_m
    r = p.wheel_radius_m
    body_half = [0.5 * p.wheelbase_m + 0.2 * r, max(0.5 * p.track_m - 0.7 * r, 0.2 * r), 0.5 * r]
    rec.log(f"{rover_path}/body", rr.Boxes3D(
        centers=[[0.0, 0.0, 0.5 * r]], half_sizes=[body_half], colors=[rgb],
        fill_mode=rr.components.FillMode.Solid), static=True)
    # Panel: 5:4 plate of the rover's panel area, its normal tilted towards the rear.
    length = math.sqrt(p.panel_area_m2 * 1.25)
    width = p.panel_area_m2 / length
    tilt = math.radians(p.panel_tilt_deg)
    rec.log(f"{rover_path}/panel", rr.Boxes3D(
        centers=[[0.0, 0.0, 1.3 * r]], half_sizes=[[0.5 * length, 0.5 * width, 0.004]],
        rotation_axis_angles=[rr.RotationAxisAngle(axis=[0.0, 1.0, 0.0], radians=-tilt)],
        colors=[tuple(int(0.55 * v) for v in rgb)], fill_mode=rr.components.FillMode.Solid), static=True)
    height = max(0.07 * span, 3.0 * r)
    # rovers on the same spot (a shared path) lean their markers different ways, so all show
    lean = 0.0 if stagger == 0 else 0.6 * height
    angle = 0.5 * math.pi * (stagger - 1)
    top = [lean * math.cos(angle), lean * math.sin(angle), 2.0 * r + height]
    rec.log(f"{rover_path}/marker", rr.Arrows3D(
        origins=[top], vectors=[[-top[0], -top[1], -height]], radii=rr.components.Radius.ui_points(1.5),
        colors=[rgb]), static=True)
    # the head: a dot of constant screen size, named on hover (labels of rovers side by side would pile up)
    rec.log(f"{rover_path}/marker/head", rr.Points3D(
        [top], radii=rr.components.Radius.ui_points(5.0), colors=[rgb], labels=[label],
        show_labels=show_label), static=True)
    hx, hy = 0.5 * p.wheelbase_m, 0.5 * p.track_m
    rec.log(f"{rover_path}/wheels", rr.Cylinders3D(
        lengths=[0.8 * r] * 4, radii=[r] * 4,
        centers=[[hx, hy, 0.0], [hx, -hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0]],
        rotation_axis_angles=[rr.RotationAxisAngle(axis=[1.0, 0.0, 0.0], degrees=90.0)] * 4,
        colors=[(40, 40, 40)], fill_mode=rr.components.FillMode.Solid), static=True)
