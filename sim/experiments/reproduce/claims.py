"""The paper's claims checked on the computed rows (``astar-po`` against ``astar-norm``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim.experiments.paper_table import paper_row
from sim.experiments.reproduce.table import environment_groups
from sim.experiments.sweep import Row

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


def _paper_value(algorithm: str, environment: str, column: str) -> float:
    row = paper_row(algorithm, environment)
    value = None if row is None else row.values[column]
    if value is None:
        raise KeyError(f"Table 1 has no {column} for {algorithm} in {environment}")
    return value


def _paper(environment: str, column: str) -> str:
    """The paper's A*-PO and A* values of a column as printed, e.g. ``28.3 vs 31.1 steps``."""
    po, norm = (getattr(paper_row(a, environment), column) for a in ("astar-po", "astar-norm"))
    return f"{po} vs {norm}" + (" steps" if column == "steps" else "")


def claims(rows: Sequence[Row]) -> list[Claim]:
    """Check the paper's claims on the computed rows (``astar-po`` against ``astar-norm``)."""
    out: list[Claim] = []
    spec = [
        ("Simulation", "steps", "Simulation: A*-PO's paths are shorter than A*'s (F1)", _paper("Simulation", "steps"),
         False, ".2f"),
        ("Simulation", "mean_elevation", "Simulation: A*-PO's paths lie lower than A*'s (F2)",
         _paper("Simulation", "mean_elevation"), False, ".3f"),
        ("Mars", "steps", "Mars: A*-PO's paths are shorter than A*'s (F1)", _paper("Mars", "steps"), False, ".1f"),
        ("Mars", "mean_elevation", "Mars: A*-PO's paths lie lower than A*'s (F2)", _paper("Mars", "mean_elevation"),
         False, ".3f"),
        ("Mars", "solar_incidence", "Mars: A*-PO's paths are better lit than A*'s (F3, higher is better)",
         _paper("Mars", "solar_incidence"), True, ".3f"),
        ("Simulation", "sim_energy_j", "Simulation, physics: A*-PO's paths cost less simulated energy than A*'s",
         "not claimed", False, ".0f"),
        ("Mars", "sim_energy_j", "Mars, physics: A*-PO's paths cost less simulated energy than A*'s",
         "not claimed", False, ".0f"),
        ("Mars", "sim_incidence", "Mars, physics: A*-PO's paths are better lit in simulation than A*'s",
         _paper("Mars", "solar_incidence") + " (planned)", True, ".3f"),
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
    paper_ratios = {g: _paper_value("astar-po", g, "time_s") / _paper_value("astar-norm", g, "time_s")
                    for g in ("Simulation", "Mars")}
    # "slightly more": at most the paper's own worst ratio, rounded up to a tenth (1.47 -> 1.5)
    limit = math.ceil(max(paper_ratios.values()) * 10) / 10
    for group, paper_ratio in paper_ratios.items():
        t = {a: [r.time_s for r in rows if group in environment_groups(r) and r.algorithm == a and r.found]
             for a in ("astar-po", "astar-norm")}
        if not (t["astar-po"] and t["astar-norm"]):
            continue
        ratio = float(np.median(t["astar-po"]) / np.median(t["astar-norm"]))
        out.append(Claim(f"{group}: A*-PO costs only slightly more search time than A* (ratio <= {limit:g}, "
                         f"the paper's own {max(paper_ratios.values()):.2f} rounded up)",
                         f"ratio {paper_ratio:.2f} (of means)",
                         f"ratio {ratio:.2f} (of medians; wall clock on a shared machine)", bool(ratio <= limit)))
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

