"""The default viewer layout stored in every recording (rerun blueprint).

The 3D world (and, on a map much larger than the rover, a second tab that follows the first
episode's rover) above the summary and events; five time-series views on the right. Each plot's
time axis starts at 0 and runs to the end of the data, so a whole episode is in view whatever the
time cursor; legends (Energy and Incidence only: the other views use the same colours) sit in the
top-left corner, where the cumulative energy curves leave room, one entry per episode and one
``planned (light)`` for all planned curves. The side
panels start collapsed to give the views the width.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from sim.recording.series import TIMELINE

if TYPE_CHECKING:
    from planner.scenarios import Scenario

#: ``(quantity, view title)`` of the time-series views, top to bottom.
PLOTS = (("energy", "Energy (J): planned vs electrical"), ("power", "Wheel power (W), colours as in Energy"),
         ("incidence", "Panel incidence: planned vs simulated"), ("speed", "Speed (m/s), colours as in Energy"),
         ("cross_track", "Cross-track error (m), colours as in Energy"))

#: The views that show a legend (top-left corner); the others use the same colours, one per episode.
LEGENDS = ("energy", "incidence")

#: A map this many times longer than the rover gets a view that follows the rover.
FOLLOW_VIEW_RATIO = 60.0


def whole_timeline() -> Any:
    """A time axis from 0 to the end of the data (rerun's default is a window around the cursor)."""
    import rerun.blueprint as rrb

    return rrb.archetypes.TimeAxis(view_range=rrb.TimeRange(
        start=rrb.TimeRangeBoundary.absolute(seconds=0.0), end=rrb.TimeRangeBoundary.infinite()))


def blueprint(scenario: Scenario, algorithms: list[str] | None = None) -> Any:
    """The default layout: the 3D world beside the plots, the summary and events below, the time panel.

    Parameters
    ----------
    algorithms
        The run's algorithms; with a large map, the follow view tracks ``<algorithms[0]>-0``.
    """
    import rerun.blueprint as rrb

    cm = scenario.costmap
    rows, cols = cm.shape
    width, height = cols * cm.cell_size_m, rows * cm.cell_size_m
    span = max(width, height)
    top = float(cm.elevation_m.max())
    relief = top - float(cm.elevation_m.min())
    # from beyond the start corner, high enough and far enough that the whole map is in view
    sr, sc = scenario.start
    gr, gc = scenario.goal
    cx, cy = 0.5 * width, 0.5 * height
    dx = cx - (sc + 0.5) * cm.cell_size_m
    dy = cy - (sr + 0.5) * cm.cell_size_m
    norm = max((dx * dx + dy * dy) ** 0.5, 1e-9)
    gx, gy = (gc - sc) * cm.cell_size_m, (gr - sr) * cm.cell_size_m
    gnorm = max((gx * gx + gy * gy) ** 0.5, 1e-9)
    back = 0.9 * span
    tx, ty = cx - 0.15 * dx, cy - 0.15 * dy  # a little towards the start, which is nearest the eye
    eye = rrb.EyeControls3D(
        position=[tx - back * dx / norm, ty - back * dy / norm, top + 1.0 * span + relief],
        look_target=[tx, ty, float(cm.elevation_m.mean())], eye_up=[0.0, 0.0, 1.0])
    world = rrb.Spatial3DView(origin="/world", name="World", eye_controls=eye,
                              contents=["$origin/**"])
    rover_length = max(scenario.rover.wheelbase_m + 2 * scenario.rover.wheel_radius_m, 1e-3)
    if algorithms and span > FOLLOW_VIEW_RATIO * rover_length:
        first = f"{algorithms[0]}-0"
        start = [(sc + 0.5) * cm.cell_size_m, (sr + 0.5) * cm.cell_size_m, float(cm.elevation_m[sr, sc])]
        back, up = 14.0 * rover_length, 7.0 * rover_length  # behind the start, facing the goal
        follow = rrb.Spatial3DView(
            origin="/world", name=f"Follow {first}",
            eye_controls=rrb.EyeControls3D(
                position=[start[0] - back * gx / gnorm, start[1] - back * gy / gnorm, start[2] + up],
                look_target=start, eye_up=[0.0, 0.0, 1.0], tracking_entity=f"/world/rover/{first}/marker"))
        world = rrb.Tabs(world, follow, active_tab=0)

    plots = []
    for quantity, title in PLOTS:
        legend = rrb.archetypes.PlotLegend(corner=rrb.components.Corner2D.LeftTop,
                                           visible=quantity in LEGENDS)
        plots.append(rrb.TimeSeriesView(origin=f"/plots/{quantity}", name=title, plot_legend=legend,
                                        axis_x=whole_timeline()))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                world,
                rrb.TextDocumentView(origin="/summary", name="Summary"),
                rrb.TextLogView(origin="/events", name="Events"),
                row_shares=[6, 3, 1.5],
            ),
            rrb.Vertical(*plots),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        collapse_panels=False,
    )
