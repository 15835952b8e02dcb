"""Rows files and Table 1: means with standard deviations per environment group, the paper beside them."""

from __future__ import annotations

import contextlib
import csv
import json
import math
import types
import typing
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import InputError
from sim.experiments.paper_table import TABLE_1, PaperRow
from sim.experiments.reproduce.spec import ALGORITHMS, LABELS
from sim.experiments.sweep import Row, SweepOutcome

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


def rows_json(outcome: SweepOutcome) -> str:
    """The text of ``rows.json``: ``json.dumps({"schema", "rows", "items"}, indent=2)`` and a newline,
    where ``items`` holds every record's :func:`sim.experiments.sweep.item_entry`.

    The item entries (nearly all of the text: every path's cells) are taken as the workers encoded
    them (:attr:`SweepOutcome.item_json`); only reused records are encoded here.
    """
    from sim.experiments.sweep import item_entry_json

    names = [f.name for f in fields(Row)]  # every field a scalar: asdict without its deep copies
    head = json.dumps({"schema": "rover.rows/1", "rows": [{n: getattr(r, n) for n in names} for r in outcome.rows],
                       "items": []}, indent=2, allow_nan=False)
    if not outcome.records:
        return head + "\n"
    items = [outcome.item_json.get(r["id"]) or item_entry_json(r) for r in outcome.records]
    assert head.endswith('"items": []\n}')
    return head[: -len("[]\n}")] + "[\n    " + ",\n    ".join(items) + "\n  ]\n}\n"


def write_rows(outcome: SweepOutcome, out: Path) -> dict[str, Path]:
    """Write ``rows.csv`` and ``rows.json`` (rows plus every planned path, :func:`rows_json`) into
    ``out``; each file is replaced at once (a temporary file renamed)."""
    from sim.recording.runfiles import write_error

    out = Path(out)
    csv_path, json_path = out / "rows.csv", out / "rows.json"
    write_rows_csv(outcome.rows, csv_path)
    tmp = json_path.with_suffix(".json.tmp")
    try:
        tmp.write_text(rows_json(outcome))
        tmp.replace(json_path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise write_error(json_path, exc) from None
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

