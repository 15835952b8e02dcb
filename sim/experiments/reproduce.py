"""Reproduce the paper's Table 1 with physics columns: environments, rows, aggregation, files, figures.

``rover reproduce`` is a sweep (:mod:`sim.experiments.sweep`) over the paper's two experiments:

* **Simulation** -- the 80 ``paper-sim:K`` environments (18 x 20 cells; for the simulator 1 m cells
  and a relief of :data:`planner.scenarios.PAPER_SIM_RELIEF_M` = 1 m, Earth gravity), the sun at its
  default (azimuth 70 deg, elevation 30 deg) only to measure incidence: the paper's runs had no solar
  criterion;
* **Mars** -- the ``mars`` case study (100 x 100 cells of 1 m, 34.4 m of relief, 30 % rocks, Mars
  gravity) with the sun at azimuth 70 and 250 deg;

each with ``runs`` obstacle-layout seeds (``0 .. runs-1``) and the algorithms ``astar``,
``astar-norm`` (the paper's "A*"), ``astar-po`` ("A*-PO") and ``pareto`` (when installed).

The pipeline writes ``rows.csv`` / ``rows.json`` (one row per environment x algorithm, see
:class:`sim.experiments.sweep.Row`), reads the CSV back to build the table (:func:`build_table`: means with
sample standard deviations per environment group and algorithm, the paper's rows beside them),
and writes ``table.md``, ``table.csv``, ``claims.md``, ``reproduce.json`` and PNG figures.
"""

from __future__ import annotations

import csv
import math
import types
import typing
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import InputError
from sim.experiments.paper_table import SOURCE, TABLE_1, PaperRow
from sim.experiments.sweep import Row, SweepConfig, SweepOutcome, SweepSpec, make_spec

#: Algorithms of ``rover reproduce`` in table order.
ALGORITHMS = ("astar", "astar-norm", "astar-po", "pareto")
#: Sun azimuths of the Mars case study.
MARS_SUN_AZIMUTHS_DEG = (70.0, 250.0)
#: Table labels of this project's algorithms.
LABELS = {
    "astar": "A* (textbook) `astar`",
    "astar-norm": "paper's A* `astar-norm`",
    "astar-po": "A*-PO `astar-po`",
    "pareto": "Pareto set `pareto` (best per column)",
}
#: Schema of ``reproduce.json``.
SCHEMA = "rover.reproduce/1"


def reproduce_spec(
    runs: int = 1, environments: Sequence[int] | None = None, simulate: bool = True,
    algorithms: Sequence[str] = ALGORITHMS, mars: bool = True,
) -> SweepSpec:
    """The sweep of ``rover reproduce`` (see the module docstring).

    Parameters
    ----------
    runs
        Obstacle-layout seeds per environment.
    environments
        ``paper-sim`` indices (default all 80).
    simulate
        Drive every distinct path in MuJoCo.
    algorithms
        Algorithms to run.
    mars
        Include the Mars case study.
    """
    from planner.scenarios import PAPER_SIM_COUNT

    if int(runs) < 1:
        raise InputError(f"--runs must be at least 1, got {runs}")
    envs = list(range(PAPER_SIM_COUNT)) if environments is None else list(environments)
    seeds = list(range(int(runs)))
    grid: list[tuple[list[str], list[int], list[float | None]]] = []
    if envs:
        grid.append(([f"paper-sim:{k}" for k in envs], seeds, [None]))
    if mars:
        grid.append((["mars"], seeds, list(MARS_SUN_AZIMUTHS_DEG)))
    return make_spec("reproduce", grid, SweepConfig(tuple(algorithms), simulate=simulate))


def parse_environments(text: str) -> list[int]:
    """Parse ``0-79``, ``0,10,20`` or ``0-79/10`` (every 10th) into paper-sim indices."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            rng, _, step = part.partition("/")
            a, _, b = rng.partition("-")
            lo, hi, st = int(a), int(b) if b else int(a), int(step) if step else 1
        except ValueError:
            raise InputError(f"bad environment list {text!r} (e.g. 0-79, 0,10,20 or 0-79/10)") from None
        if hi < lo or st < 1:
            raise InputError(f"bad environment range {part!r}")
        out += [k for k in range(lo, hi + 1, st) if k not in out]
    return out


# ------------------------------------------------------------------------------------- rows files


def _field_type(name: str) -> type:
    """The non-None type of a ``Row`` field annotation (``float | None`` -> ``float``)."""
    hint = typing.get_type_hints(Row)[name]
    if isinstance(hint, types.UnionType):
        return next(a for a in typing.get_args(hint) if a is not type(None))
    return hint


def write_rows_csv(rows: Iterable[Row], path: Path) -> None:
    """One CSV line per row, columns = :class:`Row` fields; ``None`` is an empty cell, floats round-trip."""
    names = [f.name for f in fields(Row)]
    tmp = path.with_suffix(path.suffix + ".tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for r in rows:
            w.writerow(["" if v is None else repr(v) if isinstance(v, float) else v
                        for v in (getattr(r, n) for n in names)])
    tmp.replace(path)


def read_rows_csv(path: Path) -> list[Row]:
    """The rows of a CSV written by :func:`write_rows_csv`."""
    types_ = {f.name: _field_type(f.name) for f in fields(Row)}

    def conv(name: str, text: str) -> Any:
        if text == "":
            return None
        t = types_[name]
        if t is bool:
            return text == "True"
        return t(text)

    try:
        with Path(path).open(newline="") as fh:
            reader = csv.DictReader(fh)
            return [Row(**{k: conv(k, v) for k, v in line.items()}) for line in reader]
    except (OSError, KeyError, TypeError, ValueError) as exc:
        raise InputError(f"rows file {path} cannot be read: {exc}") from None


def write_rows(outcome: SweepOutcome, out: Path) -> dict[str, Path]:
    """Write ``rows.csv`` and ``rows.json`` (rows plus every planned path) into ``out``."""
    from sim.experiments.runfiles import write_json_atomic

    out = Path(out)
    csv_path, json_path = out / "rows.csv", out / "rows.json"
    write_rows_csv(outcome.rows, csv_path)
    write_json_atomic(json_path, {"schema": "rover.rows/1", "rows": [asdict(r) for r in outcome.rows],
                                  "items": [{"id": r["id"], "paths": r["paths"], "wall_s": r["wall_s"]}
                                            for r in outcome.records]})
    return {"csv": csv_path, "json": json_path}


# ------------------------------------------------------------------------------------- aggregation


@dataclass(frozen=True)
class Stat:
    """Mean, sample standard deviation and count of a column over a group (``None`` values skipped)."""

    mean: float | None
    std: float | None
    n: int

    @classmethod
    def of(cls, values: Iterable[float | None]) -> Stat:
        """Aggregate the non-``None`` values."""
        v = np.array([x for x in values if x is not None], dtype=float)
        if v.size == 0:
            return cls(None, None, 0)
        return cls(float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0, int(v.size))

    def format(self, spec: str = ".2f", spread: bool = True) -> str:
        """``mean ± std`` (``-`` without values)."""
        if self.mean is None:
            return "-"
        if not spread or self.std is None:
            return format(self.mean, spec)
        return f"{format(self.mean, spec)} ± {format(self.std, spec.lstrip('+'))}"


#: Columns of a computed table row: key, header, the row field it aggregates, number format.
STAT_COLUMNS = (
    ("steps", "F1 steps", "steps", ".1f"),
    ("length_m", "F1 length m", "length_m", ".1f"),
    ("mean_elevation", "F2 mean elevation", "mean_elevation", ".3f"),
    ("solar_incidence", "F3 solar incidence", "solar_incidence", ".3f"),
    ("time_s", "search time s", "time_s", ".2g"),
    ("energy_j", "planned energy J", "energy_j", ".0f"),
    ("sim_energy_j", "sim energy J", "sim_energy_j", ".0f"),
    ("sim_incidence", "sim incidence", "sim_incidence", ".3f"),
    ("sim_success", "sim success", "sim_success", ".2f"),
    ("energy_rel_error", "energy error (plan-sim)/sim", "energy_rel_error", "+.2f"),
    ("incidence_error", "incidence error plan-sim", "incidence_error", "+.3f"),
)


@dataclass(frozen=True)
class TableRow:
    """One row of the reproduced Table 1: a published row (``paper`` set) or a computed one (``stats``)."""

    environment: str
    algorithm: str
    label: str
    source: str
    n: int
    stats: tuple[tuple[str, Stat], ...] = ()
    found_rate: float | None = None
    on_front_rate: float | None = None
    front_size: Stat | None = None
    paper: PaperRow | None = None

    def stat(self, key: str) -> Stat:
        """The aggregate of one column (empty for a paper row)."""
        return dict(self.stats).get(key, Stat(None, None, 0))


def environment_groups(row: Row) -> list[str]:
    """Table groups a row belongs to: ``Simulation``; ``Mars`` and ``Mars, sun 70°``; else its scenario."""
    if row.scenario.startswith("paper-sim:"):
        return ["Simulation"]
    if row.scenario == "mars":
        sun = "default" if row.sun_azimuth_deg is None else f"{row.sun_azimuth_deg:g}°"
        return ["Mars", f"Mars, sun {sun}"]
    return [row.scenario]


def build_table(rows: Sequence[Row]) -> list[TableRow]:
    """The table: per environment group, the paper's rows then one computed row per algorithm.

    Group order is first appearance (``Simulation``, ``Mars``, ``Mars, sun 70°``, ...); algorithms
    follow :data:`ALGORITHMS` then first appearance.
    """
    groups: dict[str, dict[str, list[Row]]] = {}
    for r in rows:
        for g in environment_groups(r):
            groups.setdefault(g, {}).setdefault(r.algorithm, []).append(r)
    order = {a: k for k, a in enumerate(ALGORITHMS)}
    if "Mars" in groups:  # pooled Mars right after Simulation, per-sun rows after it
        keys = [g for g in groups if not g.startswith("Mars")] + ["Mars"] + \
               sorted((g for g in groups if g.startswith("Mars, ")), key=lambda g: _sun_key(g))
    else:
        keys = list(groups)
    table: list[TableRow] = []
    for g in keys:
        for p in TABLE_1:
            if p.environment == g:
                table.append(TableRow(g, p.algorithm, p.label, "paper", 0, paper=p))
        algs = sorted(groups[g], key=lambda a: (order.get(a, len(order)), a))
        for a in algs:
            rs = groups[g][a]
            found = [r for r in rs if r.found]
            stats = tuple((key, Stat.of(getattr(r, attr) for r in found)) for key, _, attr, _ in STAT_COLUMNS)
            judged = [r.on_front for r in found if r.on_front is not None]
            table.append(TableRow(
                environment=g, algorithm=a, label=LABELS.get(a, a), source="this project", n=len(rs),
                stats=stats, found_rate=len(found) / len(rs) if rs else None,
                on_front_rate=sum(judged) / len(judged) if judged else None,
                front_size=Stat.of(r.front_size for r in found) if a == "pareto" else None,
            ))
    return table


def _sun_key(group: str) -> float:
    tail = group.rsplit(" ", 1)[-1].rstrip("°")
    try:
        return float(tail)
    except ValueError:
        return math.inf


def _cells(t: TableRow) -> list[str]:
    if t.paper is not None:
        p = t.paper
        return [p.label, t.environment, f"paper ({p.algorithm})", p.steps, "-", p.mean_elevation, p.solar_incidence,
                p.time_s, *["-"] * 6, "-", "-"]
    out = [t.label, t.environment, f"this project (n={t.n})"]
    for key, _, _, spec in STAT_COLUMNS:
        s = t.stat(key)
        if key == "solar_incidence" and t.environment == "Simulation":
            out.append("n/a")  # not a criterion there (the paper's n/a); measured values are in the CSV
        else:
            out.append(s.format(spec))
    out.append("-" if t.found_rate is None else f"{t.found_rate:.2f}")
    if t.front_size is not None:
        out.append(f"front {t.front_size.format('.1f')}")
    else:
        out.append("-" if t.on_front_rate is None else f"{t.on_front_rate:.2f}")
    return out


#: Headers of :func:`table_markdown` / :func:`write_table_csv`.
TABLE_HEADERS = ("algorithm", "environment", "source", *[h for _, h, _, _ in STAT_COLUMNS], "found",
                 "on Pareto front")


def table_markdown(table: Sequence[TableRow]) -> str:
    """The table in markdown, the paper's columns first then the physics columns (mean ± std)."""
    lines = ["| " + " | ".join(TABLE_HEADERS) + " |", "|" + "---|" * len(TABLE_HEADERS)]
    for t in table:
        lines.append("| " + " | ".join(_cells(t)) + " |")
    return "\n".join(lines) + "\n"


def write_table_csv(table: Sequence[TableRow], path: Path) -> None:
    """The aggregated table as CSV (means and standard deviations in their own columns)."""
    head = ["algorithm", "label", "environment", "source", "n"]
    for key, _, _, _ in STAT_COLUMNS:
        head += [f"{key}_mean", f"{key}_std"]
    head += ["found_rate", "on_front_rate", "front_size_mean"]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        for t in table:
            line: list[Any] = [t.algorithm, t.label, t.environment, t.source, t.n]
            for key, _, _, _ in STAT_COLUMNS:
                if t.paper is not None:
                    v = t.paper.values.get(key)
                    line += ["" if v is None else getattr(t.paper, key), ""]
                else:
                    s = t.stat(key)
                    line += ["" if s.mean is None else repr(s.mean), "" if s.std is None else repr(s.std)]
            line += ["" if t.found_rate is None else t.found_rate, "" if t.on_front_rate is None else t.on_front_rate,
                     "" if t.front_size is None or t.front_size.mean is None else t.front_size.mean]
            w.writerow(line)


# ------------------------------------------------------------------------------------- claims


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims, what the paper reports, what this project measured, and the verdict."""

    claim: str
    paper: str
    here: str
    holds: bool | None
    margin: float | None = None

    def verdict(self) -> str:
        """``holds`` (``holds marginally`` when ``margin``, the relative difference, is under 1 %),
        ``does not hold`` or ``not checked``."""
        if self.holds and self.margin is not None and abs(self.margin) < 0.01:
            return "holds marginally (< 1 %)"
        return {True: "holds", False: "does not hold", None: "not checked"}[self.holds]


def _paired(rows: Sequence[Row], group: str, attr: str, a: str, b: str) -> tuple[float, float, int, int, int] | None:
    """Means of ``attr`` for algorithms ``a`` and ``b`` over items where both found a path, and a's
    wins / ties / losses (smaller is a win)."""
    by: dict[tuple[str, str], float] = {}
    for r in rows:
        if group in environment_groups(r) and r.found and getattr(r, attr) is not None:
            by[(r.item_id, r.algorithm)] = float(getattr(r, attr))
    items = sorted({i for i, _ in by if (i, a) in by and (i, b) in by})
    if not items:
        return None
    va = np.array([by[(i, a)] for i in items])
    vb = np.array([by[(i, b)] for i in items])
    close = np.isclose(va, vb, rtol=1e-9, atol=1e-12)
    return float(va.mean()), float(vb.mean()), int(((va < vb) & ~close).sum()), int(close.sum()), \
        int(((va > vb) & ~close).sum())


def claims(rows: Sequence[Row]) -> list[Claim]:
    """Check the paper's claims on the computed rows (``astar-po`` against ``astar-norm``)."""
    out: list[Claim] = []
    spec = [
        ("Simulation", "steps", "Simulation: A*-PO's paths are shorter than A*'s (F1)", "28.3 vs 31.1 steps",
         False, ".2f"),
        ("Simulation", "mean_elevation", "Simulation: A*-PO's paths lie lower than A*'s (F2)", "0.65 vs 0.72",
         False, ".3f"),
        ("Mars", "steps", "Mars: A*-PO's paths are shorter than A*'s (F1)", "151.3 vs 161.4 steps", False, ".1f"),
        ("Mars", "mean_elevation", "Mars: A*-PO's paths lie lower than A*'s (F2)", "0.39 vs 0.45", False, ".3f"),
        ("Mars", "solar_incidence", "Mars: A*-PO's paths are better lit than A*'s (F3, higher is better)",
         "0.69 vs 0.53", True, ".3f"),
        ("Simulation", "sim_energy_j", "Simulation, physics: A*-PO's paths cost less simulated energy than A*'s",
         "not claimed", False, ".0f"),
        ("Mars", "sim_energy_j", "Mars, physics: A*-PO's paths cost less simulated energy than A*'s",
         "not claimed", False, ".0f"),
        ("Mars", "sim_incidence", "Mars, physics: A*-PO's paths are better lit in simulation than A*'s",
         "0.69 vs 0.53 (planned)", True, ".3f"),
    ]
    for group, attr, what, paper, higher, fmt in spec:
        p = _paired(rows, group, attr, "astar-po", "astar-norm")
        if p is None:
            if not attr.startswith("sim_"):
                out.append(Claim(what, paper, "no data", None))
            continue
        ma, mb, win, tie, loss = p
        if higher:
            win, loss = loss, win
        holds = bool(((ma > mb) if higher else (ma < mb)) and win > loss)
        margin = (ma - mb) / abs(mb) if mb else None
        here = (f"{format(ma, fmt)} vs {format(mb, fmt)}" + ("" if margin is None else f" ({100 * margin:+.1f} %)")
                + f"; A*-PO better in {win}, equal in {tie}, worse in {loss} of {win + tie + loss}")
        out.append(Claim(what, paper, here, holds, margin))
    for group, paper_ratio in (("Simulation", 0.28 / 0.19), ("Mars", 1.42 / 1.21)):
        t = {a: [r.time_s for r in rows if group in environment_groups(r) and r.algorithm == a and r.found]
             for a in ("astar-po", "astar-norm")}
        if not (t["astar-po"] and t["astar-norm"]):
            continue
        ratio = float(np.median(t["astar-po"]) / np.median(t["astar-norm"]))
        # "slightly more": at most 1.5, the paper's own worst ratio (0.28 / 0.19 = 1.47) rounded up
        out.append(Claim(f"{group}: A*-PO costs only slightly more search time than A* (ratio <= 1.5, "
                         "the paper's own 1.47 rounded up)",
                         f"ratio {paper_ratio:.2f} (of means)",
                         f"ratio {ratio:.2f} (of medians; wall clock on a shared machine)", bool(ratio <= 1.5)))
    for group in ("Simulation", "Mars"):
        group_rows = [r for r in rows if group in environment_groups(r)]
        if group_rows:
            missing = sorted({r.algorithm for r in group_rows if not r.found})
            out.append(Claim(f"{group}: all algorithms gave complete solution paths", "all complete",
                             "all found" if not missing else f"no path for {', '.join(missing)} in some cases",
                             not missing))
    for group in ("Simulation", "Mars"):
        judged = [r.on_front for r in rows if group in environment_groups(r) and r.algorithm == "astar-po"
                  and r.on_front is not None]
        if judged:
            k = sum(judged)
            out.append(Claim(f"{group}: A*-PO's single path is Pareto-optimal (on the exact front of the same "
                             "problem)", "\"a single, optimal path\"", f"on the front in {k} of {len(judged)}",
                             k == len(judged)))
    return out


def claims_markdown(items: Sequence[Claim]) -> str:
    """The claims as a markdown table."""
    lines = ["| claim | paper | here | verdict |", "|---|---|---|---|"]
    lines += [f"| {c.claim} | {c.paper} | {c.here} | {c.verdict()} |" for c in items]
    return "\n".join(lines) + "\n"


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

    scen, seed, sun = item_id.split("|")
    az = sun.removeprefix("sun=")
    return Item(scen, int(seed.removeprefix("seed=")), None if az == "default" else float(az))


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
    tail = item_id.rsplit("sun=", 1)[-1]
    return math.inf if tail == "default" else float(tail)


def _staircase(points: np.ndarray, maximise_y: bool) -> np.ndarray:
    """The 2-D non-dominated points (minimise x; minimise or maximise y), sorted by x."""
    from planner.pareto import nondominated

    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    keyed = pts * np.array([1.0, -1.0 if maximise_y else 1.0])
    return pts[nondominated(keyed)] if len(pts) else pts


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
        ax.set_title(item_id.replace("|", " ") + ("" if solar else
                     "\n(front searched on length, climb: shown in the measured length and energy, "
                     "a front path may look dominated)"), fontsize=8)
        ax.legend(fontsize=6)
    fig.suptitle("planned vs simulated: Pareto paths (o) and single paths")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figures(records: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    """Write the PNG figures into ``out``; returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    made = [figure_paper_sim(records, out / "paths_paper_sim.png"), figure_mars(records, out / "paths_mars.png"),
            figure_fronts(records, out / "fronts.png")]
    return [p for p in made if p is not None]


# ------------------------------------------------------------------------------------- all files


def write_report(outcome: SweepOutcome, spec: SweepSpec, out: Path, command: str | None = None,
                 make_figures: bool = True) -> dict[str, Any]:
    """Write every output of ``rover reproduce`` into ``out``; the table's computed rows are read
    back from ``rows.csv``. Returns the ``reproduce.json`` document."""
    from sim.experiments.runfiles import write_json_atomic

    out = Path(out)
    files = write_rows(outcome, out)
    rows = read_rows_csv(files["csv"])
    table = build_table(rows)
    found = claims(rows)
    md = table_markdown(table)
    (out / "table.md").write_text(md)
    write_table_csv(table, out / "table.csv")
    (out / "claims.md").write_text(claims_markdown(found))
    pngs = figures(outcome.records, out) if make_figures else []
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
                  "results": str(outcome.results_path), "figures": [str(p) for p in pngs]},
    }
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
