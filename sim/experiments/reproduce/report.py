"""The figures of ``rover reproduce`` and every file it writes (table, claims, JSON, PNGs)."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from sim.experiments.paper_table import SOURCE, TABLE_1
from sim.experiments.reproduce.claims import claims, claims_markdown
from sim.experiments.reproduce.spec import LABELS, SCHEMA
from sim.experiments.reproduce.table import (
    TableRow,
    build_table,
    table_markdown,
    write_rows,
    write_table_csv,
)
from sim.experiments.sweep import SweepOutcome, SweepSpec

# ------------------------------------------------------------------------------------- figures


def _paths_of(records: Sequence[dict[str, Any]], item_id: str) -> dict[str, list[dict[str, Any]]]:
    rec = next(r for r in records if r["id"] == item_id)
    out: dict[str, list[dict[str, Any]]] = {}
    for p in rec["paths"]:
        out.setdefault(p["algorithm"], []).append(p)
    return out


def example_item(records: Sequence[dict[str, Any]]) -> str | None:
    """The first ``paper-sim`` item where ``astar-norm`` and ``astar-po`` differ (else the first one)."""
    from sim.experiments.sweep import natural_key

    ids = sorted((r["id"] for r in records if r["id"].startswith("paper-sim:")), key=natural_key)
    for i in ids:
        p = _paths_of(records, i)
        if "astar-norm" in p and "astar-po" in p and p["astar-norm"][0]["cells"] != p["astar-po"][0]["cells"]:
            return i
    return ids[0] if ids else None


def _item(item_id: str) -> Any:
    from sim.experiments.sweep import Item

    return Item.from_id(item_id)


def _draw_path(ax: Any, cells: list[list[int]], color: str, label: str, style: str = "-") -> None:
    c = np.asarray(cells)
    ax.plot(c[:, 1], c[:, 0], style, color=color, lw=2, label=label)
    ax.plot(c[:, 1], c[:, 0], "s", color="0.5", ms=3)


def _mark_ends(ax: Any, sc: Any) -> None:
    ax.plot(sc.start[1], sc.start[0], "s", color="red", ms=9, label="start")
    ax.plot(sc.goal[1], sc.goal[0], "s", color="limegreen", ms=9, label="goal")


def figure_paper_sim(records: Sequence[dict[str, Any]], path: Path) -> Path | None:
    """Fig. 4-like: ``astar-norm`` and ``astar-po`` on one environment, over the occupancy grid and the
    elevation contour; the first cell where they diverge is a black square."""
    import matplotlib.pyplot as plt

    item_id = example_item(records)
    if item_id is None:
        return None
    sc = _item(item_id).load()
    paths = _paths_of(records, item_id)
    algs = [a for a in ("astar-norm", "astar-po") if a in paths]
    if not algs:
        return None
    occ = ~sc.costmap.passable
    elev = sc.costmap.elevation_norm
    div = None
    if len(algs) == 2:
        a, b = (paths[x][0]["cells"] for x in algs)
        div = next((a[i - 1] for i in range(min(len(a), len(b))) if a[i] != b[i]), None)
    fig, axes = plt.subplots(len(algs), 2, figsize=(10, 4.2 * len(algs)), squeeze=False)
    for row, alg in enumerate(algs):
        cells = paths[alg][0]["cells"]
        ax0, ax1 = axes[row]
        ax0.imshow(occ, cmap="gray_r", origin="upper", interpolation="nearest")
        cs = ax1.contourf(elev, levels=12, cmap="terrain", origin="upper")
        ax1.set_ylim(elev.shape[0] - 0.5, -0.5)
        fig.colorbar(cs, ax=ax1, label="elevation [0:1]")
        for ax, what in ((ax0, "occupancy grid"), (ax1, "elevation contour")):
            _draw_path(ax, cells, "deeppink", alg)
            _mark_ends(ax, sc)
            if div is not None:
                ax.plot(div[1], div[0], "s", color="black", ms=10, mfc="none", mew=2, label="divergence")
            ax.set_title(f"{LABELS.get(alg, alg)} - {what}")
            ax.set_xlabel("column")
            ax.set_ylabel("row")
        ax0.legend(loc="lower left", fontsize=7)
    fig.suptitle(f"{item_id}: paths of the paper's A* and A*-PO")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure_mars(records: Sequence[dict[str, Any]], path: Path, seed: int = 0) -> Path | None:
    """Fig. 6-like: ``astar-po`` on Mars over the contour, white at sun 70 deg, black at 250 deg
    (``astar-norm`` dashed)."""
    import matplotlib.pyplot as plt

    ids = [r["id"] for r in records if r["id"].startswith(f"mars|seed={seed}|")]
    if not ids:
        return None
    sc = _item(ids[0]).load()
    fig, ax = plt.subplots(figsize=(8, 7))
    cs = ax.contourf(sc.costmap.elevation_m, levels=20, cmap="copper")
    fig.colorbar(cs, ax=ax, label="elevation m")
    ax.imshow(np.where(~sc.costmap.passable, 1.0, np.nan), cmap="gray", vmin=0, vmax=2, alpha=0.5,
              origin="upper", interpolation="nearest")
    ax.set_ylim(sc.costmap.shape[0] - 0.5, -0.5)
    colors = ["white", "black", "cyan", "magenta"]
    for k, item_id in enumerate(sorted(ids, key=_sun_key_of_id)):
        paths = _paths_of(records, item_id)
        sun = item_id.rsplit("sun=", 1)[-1]
        color = colors[k % len(colors)]
        for alg, style in (("astar-po", "-"), ("astar-norm", "--")):
            if alg in paths:
                c = np.asarray(paths[alg][0]["cells"])
                ax.plot(c[:, 1], c[:, 0], style, color=color, lw=2 if style == "-" else 1.2,
                        label=f"{alg}, sun {sun}°")
    _mark_ends(ax, sc)
    ax.legend(loc="lower left", fontsize=8, facecolor="0.7")
    ax.set_title(f"mars (seed {seed}), relief {sc.costmap.relief_m:.1f} m, obstacles gray")
    ax.set_xlabel("column (m)")
    ax.set_ylabel("row (m)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _sun_key_of_id(item_id: str) -> float:
    sun = _item(item_id).sun_azimuth_deg
    return math.inf if sun is None else sun


def _staircase(points: np.ndarray, maximise_y: bool) -> np.ndarray:
    """The 2-D non-dominated points (minimise x; minimise or maximise y), sorted by x."""
    from planner.pareto import nondominated

    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    keyed = pts * np.array([1.0, -1.0 if maximise_y else 1.0])
    return pts[nondominated(keyed)] if len(pts) else pts


#: Characters per line of a panel's title (a panel is 5.5 in wide, the title 8 pt: about 90 fit).
_TITLE_CHARS = 70


def figure_fronts(records: Sequence[dict[str, Any]], path: Path) -> Path | None:
    """Planned vs simulated fronts of the Pareto paths and the single paths.

    With a sun criterion (Mars) the axes are energy (J) and mean panel incidence (higher is
    better), else path length (m) and energy (J): the quantities the simulator measures. Planned
    points are the planner's predictions, simulated ones MuJoCo's (electrical energy, incidence
    averaged over distance, distance driven); a dotted line links each path's two points and a
    line joins each set's 2-D non-dominated points. Planned only when nothing was simulated.
    """
    import matplotlib.pyplot as plt

    ids = [r["id"] for r in records if r["id"].startswith("mars|seed=0|")]
    ex = example_item(records)
    ids = sorted(ids, key=_sun_key_of_id) + ([ex] if ex else [])
    panels = [(i, _paths_of(records, i)) for i in ids]
    panels = [(i, p) for i, p in panels if "pareto" in p]
    if not panels:
        return None
    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 4.8), squeeze=False)
    markers = {"pareto": "o", "astar": "^", "astar-norm": "s", "astar-po": "D"}
    for ax, (item_id, paths) in zip(axes[0], panels, strict=True):
        solar = item_id.startswith("mars")

        def planned(p: dict[str, Any], solar: bool = solar) -> tuple[float, float]:
            q = p["planned"]
            return (q["energy_j"], q["solar_incidence"]) if solar else (q["length_m"], q["energy_j"])

        def simulated(p: dict[str, Any], solar: bool = solar) -> tuple[float, float] | None:
            s = p.get("simulated")
            if s is None or s["outcome"] != "reached":
                return None
            return ((s["electrical_energy_j"], s["solar_incidence_distance"]) if solar
                    else (s["distance_m"], s["electrical_energy_j"]))

        every = [p for alg in markers for p in paths.get(alg, [])]
        for which, fn, color in (("planned", planned, "tab:blue"), ("simulated", simulated, "tab:orange")):
            pts = [fn(p) for p in every]
            pts = np.array([q for q in pts if q is not None and None not in q], dtype=float)
            if len(pts):
                st = _staircase(pts, maximise_y=solar)
                ax.plot(st[:, 0], st[:, 1], "-", color=color, lw=1, label=f"{which}: non-dominated")
            for alg, mk in markers.items():
                q = [fn(p) for p in paths.get(alg, [])]
                q = np.array([v for v in q if v is not None and None not in v], dtype=float).reshape(-1, 2)
                if len(q):
                    ax.plot(q[:, 0], q[:, 1], mk, color=color, ms=7 if alg == "pareto" else 9,
                            mfc=color if which == "planned" else "none", ls="none", label=f"{alg} {which}")
        for p in every:
            a, b = planned(p), simulated(p)
            if b is not None and None not in a and None not in b:
                ax.plot([a[0], b[0]], [a[1], b[1]], ":", color="0.6", lw=0.8)
        ax.set_xlabel("energy (J)" if solar else "length / distance driven (m)")
        ax.set_ylabel("mean panel incidence (higher is better)" if solar else "energy (J)")
        ax.set_title(item_id.replace("|", " ") + ("" if solar else "\n" + textwrap.fill(
                     "(front searched on length, climb: shown in the measured length and energy, "
                     "a front path may look dominated)", width=_TITLE_CHARS)), fontsize=8)
        ax.legend(fontsize=6)
    fig.suptitle("planned vs simulated: Pareto paths (o) and single paths")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


#: The figures, in the order of ``reproduce.json``, and how two processes share them (the first
#: takes about as long as the other two; ``python -m cProfile -m sim.cli reproduce --no-sim``).
FIGURES = (("paths_paper_sim.png", figure_paper_sim), ("paths_mars.png", figure_mars), ("fronts.png", figure_fronts))
_SHARES = ((0,), (1, 2))


def _draw(records: Sequence[dict[str, Any]], out: Path, which: Sequence[int]) -> list[Path | None]:
    """Draw the figures ``FIGURES[i]`` for ``i`` in ``which`` into ``out`` (matplotlib's Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    return [FIGURES[i][1](records, out / FIGURES[i][0]) for i in which]


def figures(records: Sequence[dict[str, Any]], out: Path, workers: int = 1) -> list[Path]:
    """Write the PNG figures into ``out``; returns the files written.

    With ``workers`` of 2 or more (where there is ``fork``) two forked processes draw them at once
    (:data:`_SHARES`; the records, 0.5 MB for the 82 items, are pickled to them in milliseconds),
    each importing matplotlib itself (about a second: it is not imported before). They start with
    the sweep workers' rules (Ctrl-C is the parent's, which stops them:
    :func:`sim.experiments.workers.stop_pool`; they die with it). The files are the same bytes
    either way (a test compares them)."""
    import multiprocessing

    if workers <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        made = _draw(records, out, range(len(FIGURES)))
        return [p for p in made if p is not None]
    from concurrent.futures import ProcessPoolExecutor

    from sim.experiments.workers import ignore_sigint, signals_blocked, stop_pool

    ex = None
    try:  # a Ctrl-C held back while forking surfaces as the mask is restored: inside this try
        with signals_blocked():
            ex = ProcessPoolExecutor(max_workers=len(_SHARES), mp_context=multiprocessing.get_context("fork"),
                                     initializer=ignore_sigint)
            futures = [ex.submit(_draw, records, out, share) for share in _SHARES]
        drawn = {i: p for share, fut in zip(_SHARES, futures, strict=True)
                 for i, p in zip(share, fut.result(), strict=True)}
    except BaseException:
        if ex is not None:
            stop_pool(ex)
        raise
    ex.shutdown(wait=True)
    return [p for p in (drawn[i] for i in range(len(FIGURES))) if p is not None]


# ------------------------------------------------------------------------------------- all files


#: The note of a ``reproduce.json`` written before its figures, left as it is when the run stops there.
FIGURES_PENDING = "figures not drawn: the run stopped while drawing them (run it again: every item is reused)"


def write_report(outcome: SweepOutcome, spec: SweepSpec, out: Path, command: str | None = None,
                 make_figures: bool = True, workers: int = 1) -> dict[str, Any]:
    """Write every output of ``rover reproduce`` into ``out`` (the figures drawn by two processes
    when ``workers >= 2``: :func:`figures`). Returns the ``reproduce.json`` document.

    The table is built from the outcome's rows, which are exactly those of ``rows.csv`` (its floats
    round-trip: :func:`read_rows_csv` of the file gives them back), so it is the table of the CSV.
    ``reproduce.json`` is written before the figures too, with the note :data:`FIGURES_PENDING`,
    then again without it: a run stopped (or failed) while drawing keeps a document of its table."""
    from sim.recording.runfiles import write_json_atomic

    out = Path(out)
    files = write_rows(outcome, out)
    rows = list(outcome.rows)
    table = build_table(rows)
    found = claims(rows)
    md = table_markdown(table)
    (out / "table.md").write_text(md)
    write_table_csv(table, out / "table.csv")
    (out / "claims.md").write_text(claims_markdown(found))
    doc = {
        "schema": SCHEMA,
        "command": command,
        "source": SOURCE,
        "config": asdict(spec.config),
        "items": len(spec.items),
        "computed": outcome.computed,
        "reused": outcome.reused,
        "notes": list(outcome.notes),
        "paper": [asdict(p) for p in TABLE_1],
        "table": [_table_dict(t) for t in table],
        "claims": [asdict(c) | {"verdict": c.verdict()} for c in found],
        "files": {"rows_csv": str(files["csv"]), "rows_json": str(files["json"]),
                  "results": str(outcome.results_path), "figures": []},
    }
    if make_figures:  # a run stopped while drawing still leaves its document, which says so
        write_json_atomic(out / "reproduce.json", doc | {"notes": [*doc["notes"], FIGURES_PENDING]})
        doc["files"]["figures"] = [str(p) for p in figures(outcome.records, out, workers)]
    write_json_atomic(out / "reproduce.json", doc)
    return doc


def _table_dict(t: TableRow) -> dict[str, Any]:
    d: dict[str, Any] = {"environment": t.environment, "algorithm": t.algorithm, "label": t.label,
                         "source": t.source, "n": t.n}
    if t.paper is not None:
        d["paper"] = asdict(t.paper)
        return d
    d["stats"] = {k: asdict(s) for k, s in t.stats}
    d["found_rate"] = t.found_rate
    d["on_front_rate"] = t.on_front_rate
    d["front_size"] = None if t.front_size is None else asdict(t.front_size)
    return d
