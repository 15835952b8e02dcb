"""The ground truth in a recording, beside the orbital map the planner saw: ``world/truth/terrain``
(the fine heightfield as a mesh), ``world/truth/rocks/hazard`` and ``world/truth/rocks/drivable``
(the hidden rocks as ellipsoids, hazards in red). Toggle ``world/terrain`` and ``world/truth`` in
the viewer to compare what the planner saw with what was there."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from sim.recording.world import elevation_colors, grid_triangles

if TYPE_CHECKING:
    import rerun as rr

    from sim.world.truth import GroundTruth

#: Colours of the hidden rocks: hazards (taller than the drivable step) and drivable ones.
HAZARD_RGB = (230, 60, 40)
DRIVABLE_RGB = (150, 140, 130)


def grid_mesh(height_m: np.ndarray, spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices ``(H*W, 3)`` (vertex ``[i, j]`` at ``(j, i) * spacing``) and upward triangles of a grid."""
    h, w = height_m.shape
    ii, jj = np.mgrid[0:h, 0:w]
    vertices = np.column_stack([jj.ravel() * spacing_m, ii.ravel() * spacing_m,
                                np.asarray(height_m, dtype=float).ravel()]).astype(np.float32)
    return vertices, grid_triangles(h, w)


def log_truth(rec: rr.RecordingStream, truth: GroundTruth) -> None:
    """Log the ground truth (static)."""
    import rerun as rr

    z = np.asarray(truth.height_m, dtype=float)
    vertices, triangles = grid_mesh(z, truth.spacing_m)
    span = float(z.max() - z.min())
    colors = elevation_colors(((z - z.min()) / span if span > 0 else np.zeros_like(z)).ravel())
    rec.log("world/truth/terrain", rr.Mesh3D(vertex_positions=vertices, triangle_indices=triangles,
                                             vertex_colors=colors), static=True)
    rk = truth.rocks
    for kind, sel, rgb in (("hazard", rk.hazard, HAZARD_RGB), ("drivable", ~rk.hazard, DRIVABLE_RGB)):
        idx = np.flatnonzero(sel)
        if not len(idx):
            continue
        rec.log(f"world/truth/rocks/{kind}", rr.Ellipsoids3D(
            centers=np.column_stack([rk.x_m[idx], rk.y_m[idx], rk.z_m[idx]]),
            half_sizes=np.column_stack([rk.diameter_m[idx] / 2, rk.diameter_m[idx] / 2, rk.height_m[idx]]),
            colors=[rgb], fill_mode=rr.components.FillMode.Solid), static=True)
