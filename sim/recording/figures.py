"""Figures of a planning run (matplotlib, Agg backend: no screen needed).

:func:`plot_front` draws two panels: the Pareto front in objective space (the first two
objectives; with three or more, the third colours the points) with the single-path algorithms'
cost vectors marked, and the paths on the map (elevation shaded, rocks dark grey, front paths
coloured by their first objective, single paths drawn on top: ``astar-po`` red, the others black).
Single-path algorithms that found the same path say so in the legends
(``astar-po (= astar-norm)``): their markers and lines coincide.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from planner.errors import InputError
from planner.scenarios import Scenario

#: Marker of each single-path algorithm (others get the last one).
MARKERS = {"astar": "s", "astar-norm": "^", "astar-po": "D", "astar-po-matlab": "v"}
UNITS = {"length": "m", "energy": "J", "climb": "m", "solar": "m"}


def _label(name: str) -> str:
    return f"{name} ({UNITS.get(name, '')})"


def plot_front(
    path: Path,
    scenario: Scenario,
    names: Sequence[str],
    front: np.ndarray,
    front_paths: Sequence[np.ndarray],
    singles: Mapping[str, tuple[np.ndarray, np.ndarray]],
    title: str | None = None,
) -> Path:
    """Write the front and map figure to ``path`` (PNG) and return it.

    Parameters
    ----------
    path
        Output file; its folder must exist. Written atomically (a temporary file renamed).
    scenario
        The scenario (map, start, goal).
    names
        Objective names, at least two.
    front
        ``(m, d)`` front cost vectors (``m`` may be 0).
    front_paths
        The ``m`` front paths as ``(N, 2)`` cell arrays.
    singles
        Algorithm name -> (cost vector, ``(N, 2)`` cells) of each single-path result.
    title
        Figure title (default: scenario name and objectives).

    Raises
    ------
    InputError
        If the folder of ``path`` does not exist or cannot be written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(f"cannot write the plot {path}: folder {path.parent} does not exist")
    front = np.asarray(front, dtype=float).reshape(-1, len(names))
    fig, (ax_obj, ax_map) = plt.subplots(1, 2, figsize=(13, 5.8), constrained_layout=True)
    fig.suptitle(title or f"{scenario.name}: Pareto front over {', '.join(names)}")

    # objective space
    if len(front):
        if len(names) == 2:
            ax_obj.step(front[:, 0], front[:, 1], where="post", color="0.6", lw=1, zorder=1)
            ax_obj.scatter(front[:, 0], front[:, 1], s=14, color="tab:blue", zorder=2,
                           label=f"pareto front ({len(front)} paths)")
        else:
            sc = ax_obj.scatter(front[:, 0], front[:, 1], s=14, c=front[:, 2], cmap="viridis", zorder=2,
                                label=f"pareto front ({len(front)} paths)")
            fig.colorbar(sc, ax=ax_obj, label=_label(names[2]))
    from sim.recording.world import shared_path_groups

    order = list(singles)
    alg_colour = {alg: "tab:red" if alg == "astar-po" else "k" for alg in order}
    same: dict[str, list[str]] = {}
    for group in shared_path_groups([(alg, cells) for alg, (_, cells) in singles.items()]):
        for i, alg in enumerate(group):
            same[alg] = group[:i]
    names_shown = {alg: f"{alg} (= {', '.join(same[alg])})" if same.get(alg) else alg for alg in order}
    for alg, (vec, _) in singles.items():
        ax_obj.scatter([vec[0]], [vec[1]], s=70, marker=MARKERS.get(alg, "o"), facecolors="none",
                       edgecolors=alg_colour[alg], linewidths=1.6, zorder=3, label=names_shown[alg])
    ax_obj.set_xlabel(_label(names[0]))
    ax_obj.set_ylabel(_label(names[1]))
    ax_obj.grid(alpha=0.3)
    if len(front) or singles:
        ax_obj.legend(fontsize=8)

    # map: x = col, y = row (row 0 is south, so origin='lower')
    cm = scenario.costmap
    ax_map.imshow(cm.elevation_m, origin="lower", cmap="terrain", alpha=0.85)
    rocks = np.ma.masked_where(~cm.obstacle.astype(bool), np.ones(cm.shape))
    ax_map.imshow(rocks, origin="lower", cmap="gray_r", vmin=0, vmax=1.6, interpolation="nearest")
    if len(front_paths):
        colours = matplotlib.colormaps["plasma"](np.linspace(0, 0.9, len(front_paths)))
        for cells, colour in zip(front_paths, colours, strict=True):
            ax_map.plot(cells[:, 1], cells[:, 0], color=colour, lw=1.2, alpha=0.8)
    styles = ("-", "--", "-.", ":")
    for i, (alg, (_, cells)) in enumerate(singles.items()):
        ax_map.plot(cells[:, 1], cells[:, 0], color=alg_colour[alg], lw=2.2 if not same.get(alg) else 1.4,
                    ls=styles[i % len(styles)], alpha=0.95, label=names_shown[alg])
    ax_map.plot([scenario.start[1]], [scenario.start[0]], "o", color="lime", mec="k", ms=8, label="start")
    ax_map.plot([scenario.goal[1]], [scenario.goal[0]], "*", color="gold", mec="k", ms=12, label="goal")
    ax_map.set_xlabel("col")
    ax_map.set_ylabel("row")
    ax_map.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax_map.set_title(f"paths (front coloured by {names[0]}, low to high)", fontsize=9)

    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".png", dir=path.parent)
        os.close(fd)
        fig.savefig(tmp, dpi=120)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the figure ordinary permissions
        os.replace(tmp, path)
    except OSError as exc:
        raise InputError(f"cannot write the plot {path}: {exc.strerror or exc}") from None
    finally:
        plt.close(fig)
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
    return path
