"""The default viewer layout stored in every recording (rerun blueprint)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from sim.recording.series import TIMELINE

if TYPE_CHECKING:
    from planner.scenarios import Scenario


def blueprint(scenario: Scenario) -> Any:
    """The default layout: the 3D world beside the plots, the summary and events below, the time panel."""
    import rerun.blueprint as rrb

    cm = scenario.costmap
    rows, cols = cm.shape
    width, height = cols * cm.cell_size_m, rows * cm.cell_size_m
    span = max(width, height)
    top = float(cm.elevation_m.max())
    eye = rrb.EyeControls3D(  # from beyond the start corner, looking at the map's centre
        position=[-0.35 * width, -0.35 * height, top + 0.6 * span],
        look_target=[0.5 * width, 0.5 * height, float(cm.elevation_m.mean())], eye_up=[0.0, 0.0, 1.0])

    plots = [
        rrb.TimeSeriesView(origin=f"/plots/{q}", name=title)
        for q, title in (("energy", "Energy (J)"), ("power", "Wheel power (W)"),
                         ("incidence", "Panel incidence"), ("speed", "Speed (m/s)"),
                         ("cross_track", "Cross-track error (m)"))
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="/world", name="World", eye_controls=eye),
                rrb.Tabs(rrb.TextDocumentView(origin="/summary", name="Summary"),
                         rrb.TextLogView(origin="/events", name="Events")),
                row_shares=[3, 1],
            ),
            rrb.Vertical(*plots),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE, state="expanded"),
        collapse_panels=False,
    )
