"""Planned versus simulated: table rows, the markdown summary and the ``rover.run/1`` JSON document.

Errors are stated against the simulation: ``energy_rel_error = (planned - electrical) / electrical``
(the planner predicts battery energy) and ``incidence_error = planned - simulated`` with the
simulated incidence averaged over distance (the planner's is a length-weighted mean over moves).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from planner.objectives import PathMetrics
from planner.scenarios import Scenario
from sim.physics.trace import EpisodeTrace

SCHEMA = "rover.run/1"


@dataclass(frozen=True)
class Comparison:
    """One planned path next to its episode (and, in a ground-truth world, the same cell path's
    predicted cost on the true ground: ``true_cost``, so that prediction error splits into map error,
    planned minus true cost, and model error, true cost minus simulated)."""

    algorithm: str
    path_index: int
    planned: PathMetrics
    trace: EpisodeTrace
    true_cost: PathMetrics | None = None
    omniscient: dict[str, Any] | None = None

    @property
    def energy_rel_error(self) -> float | None:
        """``(planned - simulated electrical) / simulated electrical``; ``None`` without energy."""
        e = self.trace.electrical_energy_j
        return (self.planned.energy_j - e) / e if e > 0 else None

    @property
    def incidence_error(self) -> float | None:
        """Planned minus simulated (distance-averaged) mean incidence; ``None`` without a sun."""
        p, s = self.planned.solar_incidence, self.trace.solar_incidence_distance
        return None if p is None or s is None else p - s

    def to_dict(self) -> dict[str, Any]:
        """The ``episodes[]`` entry of ``rover.run/1``."""
        t = self.trace
        out = {
            "algorithm": self.algorithm,
            "path_index": self.path_index,
            "outcome": t.outcome,
            "reason": t.reason,
            "planned": {
                "length_m": self.planned.length_m,
                "energy_j": self.planned.energy_j,
                "solar_incidence": self.planned.solar_incidence,
                "steps": self.planned.steps,
                "mean_elevation": self.planned.mean_elevation,
                "climb_m": self.planned.climb_m,
            },
            "simulated": t.summary(),
            "errors": {
                "energy_rel": self.energy_rel_error,
                "incidence": self.incidence_error,
            },
            "cells": [[int(r), int(c)] for r, c in t.cells],
            "recording": None,
            **self.world_dict(),
        }
        if self.true_cost is not None:
            out["errors"]["energy_rel_map"], out["errors"]["energy_rel_model"] = self.error_split
        return out

    def world_dict(self) -> dict[str, Any]:
        """What a ground-truth world adds to the episode entry (nothing when the map is the world)."""
        out = dict(self.trace.extras)
        if self.omniscient is not None:
            out["omniscient"] = self.omniscient
            o_len, o_e = self.omniscient.get("length_m"), self.omniscient.get("energy_j")
            t = self.trace
            out["overhead"] = {
                "distance_rel": t.distance_m / o_len - 1 if o_len and t.outcome == "reached" else None,
                "energy_rel": t.electrical_energy_j / o_e - 1 if o_e and t.outcome == "reached" else None,
            }
        if self.true_cost is not None:
            out["true_cost"] = {"energy_j": self.true_cost.energy_j, "solar_incidence": self.true_cost.solar_incidence,
                                "climb_m": self.true_cost.climb_m, "length_m": self.true_cost.length_m}
        return out

    @property
    def error_split(self) -> tuple[float | None, float | None]:
        """``(map, model)`` parts of ``energy_rel_error`` (they add up to it): planned minus true-ground
        prediction, and true-ground prediction minus simulated, both over simulated electrical energy."""
        e = self.trace.electrical_energy_j
        if self.true_cost is None or e <= 0:
            return None, None
        return (self.planned.energy_j - self.true_cost.energy_j) / e, (self.true_cost.energy_j - e) / e


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None or not math.isfinite(value) else format(value, spec)


#: Column headers of :func:`table_rows`.
TABLE_COLUMNS = ("algorithm", "k", "outcome", "length m (plan/sim)", "energy J (plan/sim)",
                 "energy err", "incidence (plan/sim)", "inc err", "duration s", "max xtrack m", "rocks")


#: Columns a ground-truth world adds: the same cell path's energy predicted on the true ground,
#: the error split (map, model), contacts with hidden hazard / drivable rocks, replans, and the
#: distance and energy driven over the omniscient plan's (reached drives only).
WORLD_COLUMNS = ("energy J true", "err map/model", "hazard/drivable", "replans", "over omniscient m/J")


def table_columns(comparisons: list[Comparison]) -> tuple[str, ...]:
    """:data:`TABLE_COLUMNS`, plus :data:`WORLD_COLUMNS` when an episode drove a ground truth."""
    return TABLE_COLUMNS + (WORLD_COLUMNS if any(c.true_cost is not None for c in comparisons) else ())


def table_rows(comparisons: list[Comparison]) -> list[tuple[str, ...]]:
    """One row of strings per comparison, in :func:`table_columns` order."""
    world = any(c.true_cost is not None for c in comparisons)
    rows = []
    for c in comparisons:
        t = c.trace
        err = c.energy_rel_error
        row: tuple[str, ...] = (
            c.algorithm, str(c.path_index), t.outcome,
            f"{c.planned.length_m:.1f} / {t.distance_m:.1f}",
            f"{c.planned.energy_j:.0f} / {t.electrical_energy_j:.0f}",
            "-" if err is None else f"{100 * err:+.1f}%",
            f"{_fmt(c.planned.solar_incidence, '.3f')} / {_fmt(t.solar_incidence_distance, '.3f')}",
            _fmt(c.incidence_error, "+.3f"),
            f"{t.duration_s:.0f}", f"{t.max_cross_track_m:.2f}", str(t.rock_contacts),
        )
        if world:
            split = c.error_split
            over = c.world_dict().get("overhead")
            row += (
                "-" if c.true_cost is None else f"{c.true_cost.energy_j:.0f}",
                " / ".join("-" if v is None else f"{100 * v:+.1f}%" for v in split),
                f"{t.extras.get('hazard_contacts', '-')} / {t.extras.get('drivable_contacts', '-')}",
                str(t.extras.get("replans", "-")),
                " / ".join("-" if v is None else f"{100 * v:+.0f}%" for v in over.values()) if over else "-",
            )
        rows.append(row)
    return rows


def summary_markdown(scenario: Scenario, comparisons: list[Comparison]) -> str:
    """A markdown table of planned vs simulated (for the recording's ``summary``)."""
    lines = [f"# {scenario.name} (seed {scenario.seed})", "",
             "| " + " | ".join(table_columns(comparisons)) + " |",
             "|" + "---|" * len(table_columns(comparisons))]
    lines += ["| " + " | ".join(r) + " |" for r in table_rows(comparisons)]
    return "\n".join(lines) + "\n"


def run_document(
    scenario: Scenario,
    comparisons: list[Comparison],
    *,
    plans: list[dict[str, Any]] | None = None,
    complete: bool = True,
    command: str | None = None,
    extra: dict[str, Any] | None = None,
    recording: str | None = None,
    world: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The ``rover.run/1`` document (see the README): scenario, grid, gravity, sun and episodes
    (and ``world`` for a ground-truth world)."""
    cm = scenario.costmap
    sun = scenario.sun
    doc: dict[str, Any] = {
        "schema": SCHEMA,
        "scenario": scenario.name,
        "seed": scenario.seed,
        "grid": {"rows": cm.shape[0], "cols": cm.shape[1], "cell_size_m": cm.cell_size_m,
                 "relief_m": cm.relief_m, "start": list(scenario.start), "goal": list(scenario.goal)},
        "gravity_mps2": scenario.gravity_mps2,
        "sun": None if sun is None else {"azimuth_deg": sun.azimuth_deg,
                                         "elevation_deg": sun.elevation_deg},
        "rover": scenario.rover.to_dict(),
        "complete": complete,
        "command": command,
        "plans": plans or [],
        "episodes": [dict(c.to_dict(), recording=recording) for c in comparisons],
        "recording": recording,
    }
    if world is not None:
        doc["world"] = world
    if extra:
        doc.update(extra)
    return doc
