"""The static world of a recording: terrain mesh, rocks, sun, start and goal, the planned paths.

Planned paths are labelled in the 3D view (``<algorithm>-<k>``; the first path of each algorithm
shows its label). Paths that are identical cell for cell are drawn side by side, a fraction of a
cell apart, so that none hides another, and labelled once, ``a-0 = b-0 (same path)``. An elevation
scale (a column of boxes as tall as the terrain's relief, labelled with the lowest and highest
elevation) stands beside the map.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from planner.grid import cell_to_world

if TYPE_CHECKING:
    import rerun as rr

    from planner.plan import PlanResult
    from planner.scenarios import Scenario

#: Height of the rock boxes drawn on obstacle cells, as a fraction of the cell size.
ROCK_HEIGHT_FRACTION = 0.3

#: Height of the planned paths above the terrain, metres (keeps them visible over the mesh).
PLAN_LIFT_M = 0.05

#: Width of the planned paths and driven trajectories, in UI points (screen pixels at 100 %
#: scaling, whatever the map's size: 3 cm lines vanish on a 100 m map).
LINE_RADIUS_UI = 1.6

#: Lateral spacing of identical paths drawn side by side, as a fraction of the cell size.
SHARED_PATH_SPACING = 0.15

#: Colour of the rock boxes: a cool grey that stands out from the warm terrain ramp.
ROCK_COLOUR = (150, 165, 185)

#: Colours (RGB) given to the algorithms in the order of the run's algorithm list.
PALETTE: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
)

#: Names of the :data:`PALETTE` colours (for the text that says which colour is which algorithm).
PALETTE_NAMES = ("blue", "orange", "green", "red", "purple", "brown", "pink", "grey", "olive", "cyan")

#: Stops of the elevation colour ramp (low to high): deep basalt to pale dust.
_ELEVATION_STOPS = np.array(
    [[40, 30, 60], [110, 50, 40], [180, 90, 50], [220, 160, 100], [250, 235, 200]], dtype=float
)


def elevation_colors(elevation_norm: np.ndarray) -> np.ndarray:
    """RGB ``uint8`` colours of normalised elevations in [0, 1] (a dark-to-pale ramp).

    Parameters
    ----------
    elevation_norm
        Array of any shape with values in [0, 1] (clipped).

    Returns
    -------
    numpy.ndarray
        ``uint8`` array of shape ``elevation_norm.shape + (3,)``.
    """
    e = np.clip(np.asarray(elevation_norm, dtype=float), 0.0, 1.0)
    pos = e * (len(_ELEVATION_STOPS) - 1)
    lo = np.minimum(np.floor(pos).astype(np.int64), len(_ELEVATION_STOPS) - 2)
    frac = (pos - lo)[..., None]
    rgb = _ELEVATION_STOPS[lo] * (1.0 - frac) + _ELEVATION_STOPS[lo + 1] * frac
    return np.round(rgb).astype(np.uint8)


def grid_triangles(h: int, w: int) -> np.ndarray:
    """``(2 (h-1)(w-1), 3)`` uint32 counter-clockwise (upward-facing) triangles of an ``h x w`` vertex
    grid whose vertex ``r*w + c`` is row ``r`` (+y), column ``c`` (+x)."""
    idx = np.arange(h * w, dtype=np.uint32).reshape(h, w)
    a = idx[:-1, :-1].ravel()  # (r, c)
    b = idx[:-1, 1:].ravel()  # (r, c+1): +x
    c = idx[1:, :-1].ravel()  # (r+1, c): +y
    d = idx[1:, 1:].ravel()
    return np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])


def terrain_mesh(
    elevation_m: np.ndarray, elevation_norm: np.ndarray, cell_size_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Triangle mesh of a terrain grid with one vertex per cell centre.

    Parameters
    ----------
    elevation_m
        ``(H, W)`` heights of the cell centres, metres.
    elevation_norm
        ``(H, W)`` heights normalised to [0, 1] (for the colours).
    cell_size_m
        Cell edge length, metres.

    Returns
    -------
    vertices, triangles, colors
        ``(H*W, 3)`` float32 positions (vertex ``r*W + c`` is cell ``(r, c)``), ``(2*(H-1)*(W-1),
        3)`` uint32 counter-clockwise (upward-facing) triangles and ``(H*W, 3)`` uint8 colours.
    """
    elevation_m = np.asarray(elevation_m, dtype=float)
    h, w = elevation_m.shape
    rows, cols = np.mgrid[0:h, 0:w]
    xy = cell_to_world(np.stack([rows, cols], axis=-1).reshape(-1, 2), cell_size_m)
    vertices = np.column_stack([xy, elevation_m.reshape(-1)]).astype(np.float32)
    triangles = grid_triangles(h, w)
    colors = elevation_colors(np.asarray(elevation_norm).reshape(-1))
    return vertices, triangles, colors


def algorithm_colour(algorithm: str, algorithms: Sequence[str]) -> tuple[int, int, int]:
    """The colour of an algorithm: its place in the run's list, or a stable one for an unlisted name."""
    try:
        i = list(algorithms).index(algorithm)
    except ValueError:
        i = len(algorithms) + sum(algorithm.encode())  # stable colour for an unlisted name
    return PALETTE[i % len(PALETTE)]


def colour_name(algorithm: str, algorithms: Sequence[str]) -> str:
    """The name of :func:`algorithm_colour` (``blue``, ``orange``, ...)."""
    return PALETTE_NAMES[PALETTE.index(algorithm_colour(algorithm, algorithms))]


def shared_path_groups(paths: Sequence[tuple[str, np.ndarray]]) -> list[list[str]]:
    """Names of the paths that are identical cell for cell, in groups of two or more (input order).

    Parameters
    ----------
    paths
        ``(name, (N, 2) cells)`` pairs, e.g. ``("astar-po-0", cells)``.
    """
    groups: dict[bytes, list[str]] = {}
    for name, cells in paths:
        arr = np.ascontiguousarray(np.asarray(cells, dtype=np.int64).reshape(-1, 2))
        if len(arr):
            groups.setdefault(arr.tobytes(), []).append(name)
    return [names for names in groups.values() if len(names) > 1]


def offset_sideways(xy: np.ndarray, offset: float) -> np.ndarray:
    """A polyline moved ``offset`` metres to its left (perpendicular to each segment, in the plane)."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 2 or offset == 0.0:
        return xy.copy()
    d = np.gradient(xy, axis=0)
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    d = np.divide(d, norm, out=np.zeros_like(d), where=norm > 0)
    return xy + offset * np.column_stack([-d[:, 1], d[:, 0]])


def lighter(rgb: tuple[int, int, int], amount: float = 0.5) -> tuple[int, int, int]:
    """``rgb`` moved ``amount`` of the way towards white."""
    r, g, b = (int(round(v + (255 - v) * amount)) for v in rgb)
    return (r, g, b)


def log_world(rec: rr.RecordingStream, scenario: Scenario, results: list[PlanResult],
              algorithms: Sequence[str]) -> None:
    """Log the static world: terrain, obstacles, the sun and every planned path.

    Parameters
    ----------
    results
        The run's plan results; path ``k`` of algorithm ``a`` goes to ``world/plan/a/k``.
    """
    import rerun as rr

    cm = scenario.costmap
    s = cm.cell_size_m
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    vertices, triangles, colors = terrain_mesh(cm.elevation_m, cm.elevation_norm, s)
    rec.log("world/terrain", rr.Mesh3D(vertex_positions=vertices, triangle_indices=triangles,
                                       vertex_colors=colors), static=True)
    rocks = np.argwhere(cm.obstacle)
    if len(rocks):
        hz = 0.5 * ROCK_HEIGHT_FRACTION * s
        xy = cell_to_world(rocks, s)
        z = cm.elevation_m[rocks[:, 0], rocks[:, 1]] + hz
        rec.log("world/obstacles", rr.Boxes3D(
            centers=np.column_stack([xy, z]), half_sizes=[0.4 * s, 0.4 * s, hz],
            colors=[ROCK_COLOUR], fill_mode=rr.components.FillMode.Solid), static=True)
    _log_sun(rec, scenario)
    _log_endpoints(rec, scenario)
    _log_elevation_scale(rec, scenario)
    named = [(f"{r.algorithm}-{k}", np.asarray(m.cells, dtype=np.int64).reshape(-1, 2))
             for r in results for k, m in enumerate(r.paths)]
    groups = {name: group for group in shared_path_groups(named) for name in group}
    labels: list[tuple[np.ndarray, str, tuple[int, int, int]]] = []  # (polyline, text, colour)
    for result in results:
        rgb = algorithm_colour(result.algorithm, algorithms)
        for k, metrics in enumerate(result.paths):
            cells = np.asarray(metrics.cells, dtype=np.int64).reshape(-1, 2)
            if len(cells) == 0:
                continue
            name = f"{result.algorithm}-{k}"
            group = groups.get(name, [name])
            xy = offset_sideways(cell_to_world(cells, s),
                                 (group.index(name) - 0.5 * (len(group) - 1)) * SHARED_PATH_SPACING * s)
            z = cm.elevation_m[cells[:, 0], cells[:, 1]] + PLAN_LIFT_M
            line = np.column_stack([xy, z])
            text = " = ".join(group) + " (same path)" if len(group) > 1 else name
            rec.log(f"world/plan/{result.algorithm}/{k}", rr.LineStrips3D(
                [line], radii=rr.components.Radius.ui_points(LINE_RADIUS_UI), colors=[rgb], labels=[text],
                show_labels=False), static=True)
            # one label per algorithm (its first path) and per shared path, at the first member
            if group.index(name) == 0 and (k == 0 or len(group) > 1):
                labels.append((line, text, rgb))
    _log_plan_labels(rec, labels, 0.05 * s)


def point_along(line: np.ndarray, fraction: float) -> np.ndarray:
    """The point ``fraction`` of the way along a polyline (by length)."""
    line = np.asarray(line, dtype=float)
    if len(line) == 1:
        return line[0].copy()
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    total = float(seg.sum())
    if total == 0.0:
        return line[0].copy()
    target = min(max(fraction, 0.0), 1.0) * total
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    i = int(min(np.searchsorted(cum, target, side="right") - 1, len(seg) - 1))
    t = (target - cum[i]) / seg[i] if seg[i] > 0 else 0.0
    return line[i] + t * (line[i + 1] - line[i])


def _log_plan_labels(rec: rr.RecordingStream, labels: list[tuple[np.ndarray, str, tuple[int, int, int]]],
                     radius: float) -> None:
    """The planned paths' names, as labelled points spread along the paths (20 % to 60 % of the
    way, one fraction per label) so that labels of paths that run close do not pile up."""
    import rerun as rr

    if not labels:
        return
    n = len(labels)
    fractions = [0.4] if n == 1 else list(np.linspace(0.2, 0.6, n))
    points = [point_along(line, f) for (line, _, _), f in zip(labels, fractions, strict=True)]
    rec.log("world/plan_labels", rr.Points3D(
        np.array(points), radii=radius, colors=[c for _, _, c in labels], labels=[t for _, t, _ in labels],
        show_labels=True), static=True)


def _log_sun(rec: rr.RecordingStream, scenario: Scenario) -> None:
    import rerun as rr

    sun = scenario.sun
    if sun is None:
        return
    cm = scenario.costmap
    rows, cols = cm.shape
    span = max(rows, cols) * cm.cell_size_m
    x, y = free_corners(scenario, 0.15)[0]
    origin = [x, y, float(cm.elevation_m.max()) + 0.1 * span]
    rec.log("world/sun", rr.Arrows3D(
        origins=[origin], vectors=[sun.direction * 0.25 * span], radii=0.01 * span,
        colors=[(255, 200, 0)],
        labels=[f"sun: azimuth {sun.azimuth_deg:g} deg, elevation {sun.elevation_deg:g} deg"]),
        static=True)


def _log_endpoints(rec: rr.RecordingStream, scenario: Scenario) -> None:
    import rerun as rr

    sc = scenario
    cm = sc.costmap
    cells = np.array([sc.start, sc.goal], dtype=np.int64)
    xy = cell_to_world(cells, cm.cell_size_m)
    z = cm.elevation_m[cells[:, 0], cells[:, 1]] + PLAN_LIFT_M
    rec.log("world/endpoints", rr.Points3D(
        np.column_stack([xy, z]), radii=0.2 * cm.cell_size_m, colors=[(0, 200, 0), (220, 0, 0)],
        labels=["start", "goal"]), static=True)


def free_corners(scenario: Scenario, inset: float) -> list[tuple[float, float]]:
    """The map's corners, farthest from the start and the goal first, moved ``inset`` of the map inwards.

    The sun arrow goes to the first, the elevation scale beside the second, so that their labels
    cover neither endpoint's label nor each other.
    """
    cm = scenario.costmap
    rows, cols = cm.shape
    w, h = cols * cm.cell_size_m, rows * cm.cell_size_m
    ends = cell_to_world(np.array([scenario.start, scenario.goal], dtype=np.int64), cm.cell_size_m)
    corners = np.array([[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]])
    clearance = np.linalg.norm(corners[:, None, :] - ends[None], axis=2).min(axis=1)
    centre = np.array([0.5 * w, 0.5 * h])
    return [(float(x), float(y)) for x, y in corners[np.argsort(-clearance, kind="stable")]
            + 2.0 * inset * (centre - corners[np.argsort(-clearance, kind="stable")])]


def _log_elevation_scale(rec: rr.RecordingStream, scenario: Scenario, segments: int = 8) -> None:
    """A colour scale for the terrain: stacked boxes from the lowest to the highest elevation, beside the map."""
    import rerun as rr

    cm = scenario.costmap
    rows, cols = cm.shape
    s = cm.cell_size_m
    w, h = cols * s, rows * s
    lo, hi = float(cm.elevation_m.min()), float(cm.elevation_m.max())
    span = max(w, h)
    tall = max(hi - lo, 0.25 * span)  # a colour bar, as tall as the relief or a quarter of the map
    side = 0.025 * span
    cx, cy = free_corners(scenario, 0.0)[1]
    x = cx + (3.0 * side if cx > 0.5 * w else -3.0 * side)  # just outside the map, by that corner
    y = cy + (-side if cy > 0.5 * h else side)
    edges = np.linspace(lo, lo + tall, segments + 1)
    centres = np.column_stack([np.full(segments, x), np.full(segments, y), 0.5 * (edges[:-1] + edges[1:])])
    half = [[side, side, 0.5 * tall / segments]] * segments
    colours = elevation_colors((np.arange(segments) + 0.5) / segments)
    rec.log("world/elevation_scale", rr.Boxes3D(
        centers=centres, half_sizes=half, colors=colours, fill_mode=rr.components.FillMode.Solid), static=True)
    # labels on points of their own: a label takes its entity's colour, and the pale top box's is unreadable
    ends = [[x, y, lo], [x, y, lo + tall]]
    rec.log("world/elevation_scale/labels", rr.Points3D(
        ends, radii=rr.components.Radius.ui_points(0.5), colors=[(60, 40, 30)],
        labels=[f"low {lo:.1f} m", f"terrain colours: high {hi:.1f} m"], show_labels=True), static=True)
