"""A sweep's results: one item run through the pipeline into its record and rows, the JSONL file."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import InputError
from sim.experiments.sweep.spec import WALL_CLOCK_FIELDS, Item, SweepConfig, pareto_available, simulator_available


@dataclass(frozen=True)
class Row:
    """One algorithm on one item.

    For a single-path algorithm the path columns describe its path; for ``pareto`` they are the
    best value per column over the front's paths (fewest steps, shortest, lowest, best lit, least
    energy, least climb) and ``front_size`` counts the paths. ``on_front``, ``dominated_by`` and
    ``hypervolume_share`` judge a single path against the front of the same item (``None`` without
    ``pareto``). The ``sim_*`` columns (``None`` without simulation) describe the path's episode, or
    for ``pareto`` all of the front's episodes: ``sim_success`` is the fraction that reached the
    goal, ``sim_energy_j`` the least and ``sim_incidence`` the best of the reached ones, the errors
    means over all. Errors follow :class:`sim.experiments.compare.Comparison`: ``energy_rel_error = (planned -
    simulated electrical) / simulated``, ``incidence_error = planned - simulated``.
    ``time_s`` is the search's wall-clock time. In a ground-truth world (``world = "rough"``)
    ``hazard_contacts`` sums the episodes' contacts with hidden hazard rocks and the energy error
    splits into its map part (planned minus the same path on the true ground) and model part
    (true-ground prediction minus simulated), means over the episodes.
    """

    item_id: str
    scenario: str
    seed: int
    sun_azimuth_deg: float | None
    algorithm: str
    found: bool
    steps: int | None
    length_m: float | None
    mean_elevation: float | None
    solar_incidence: float | None
    energy_j: float | None
    climb_m: float | None
    expansions: int
    front_size: int | None
    on_front: bool | None
    dominated_by: int | None
    hypervolume_share: float | None
    sim_outcome: str | None
    sim_success: float | None
    sim_distance_m: float | None
    sim_energy_j: float | None
    sim_incidence: float | None
    energy_rel_error: float | None
    incidence_error: float | None
    time_s: float
    hazard_contacts: int | None = None
    energy_rel_error_map: float | None = None
    energy_rel_error_model: float | None = None

    def identity(self) -> dict[str, Any]:
        """Every field but the wall-clock ones (equal whatever the backend and worker count)."""
        return {k: v for k, v in asdict(self).items() if k not in WALL_CLOCK_FIELDS}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Row:
        """Rebuild a row from :func:`dataclasses.asdict` output (e.g. a JSONL record)."""
        return cls(**{f.name: data.get(f.name) for f in fields(cls)})


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_sweep` returns.

    Attributes
    ----------
    rows
        Every row of every item of the spec, sorted by item id then algorithm order.
    records
        The JSONL records (``id``, ``rows``, ``paths``, ``wall_s``), sorted by item id.
    computed, reused
        Items computed by this call and items taken from the results file.
    results_path
        The JSONL file.
    notes
        Things the user should know (e.g. ``pareto`` skipped because it is not installed).
    item_json
        :func:`item_entry_json` of the items computed by this call, by item id (encoded where the
        item ran, in a worker process when there are several).
    """

    rows: tuple[Row, ...]
    records: tuple[dict[str, Any], ...]
    computed: int
    reused: int
    results_path: Path
    notes: tuple[str, ...] = field(default_factory=tuple)
    item_json: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Finished:
    """A computed item as a worker hands it back: the record and its two JSON encodings.

    Attributes
    ----------
    record
        The JSONL record (:func:`run_item`).
    encoded
        ``json.dumps(record)`` (the results-file line without the fingerprint, :func:`results_line`).
    item_json
        :func:`item_entry_json` of the record (its entry in ``rows.json``).
    """

    record: dict[str, Any]
    encoded: str
    item_json: str


def finish_item(item: Item, config: SweepConfig) -> Finished:
    """:func:`run_item` and the JSON of its record, encoded here (in the worker that ran the item)."""
    record = run_item(item, config)
    return Finished(record, json.dumps(record, allow_nan=False), item_entry_json(record))


def results_line(fingerprint: str, encoded: str) -> str:
    """The results-file line of a record: ``json.dumps({"fingerprint": fingerprint, **record})``
    from the record's own encoding ``encoded`` (a JSON object with at least one key)."""
    if not encoded.startswith('{"'):
        raise ValueError("a record must be a non-empty JSON object")
    return '{"fingerprint": ' + json.dumps(fingerprint) + ", " + encoded[1:]


def item_entry(record: dict[str, Any]) -> dict[str, Any]:
    """The entry of one item in ``rows.json``: its ``id``, ``paths`` and ``wall_s``."""
    return {"id": record["id"], "paths": record["paths"], "wall_s": record["wall_s"]}


def item_entry_json(record: dict[str, Any]) -> str:
    """:func:`item_entry` as ``json.dumps(..., indent=2)`` prints it inside ``rows.json``'s ``items``
    list (two levels deep: every line after the first indented by four spaces)."""
    return json.dumps(item_entry(record), indent=2, allow_nan=False).replace("\n", "\n    ")


# ------------------------------------------------------------------------------------- one item


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _best(values: list[Any], pick: Callable[[list[Any]], Any]) -> Any:
    values = [v for v in values if v is not None]
    return pick(values) if values else None


def _mean(values: list[float | None]) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else None


def run_item(item: Item, config: SweepConfig) -> dict[str, Any]:
    """Plan (and simulate) every algorithm of ``config`` on one item; the item's JSONL record.

    The record holds ``id``, ``rows`` (one :class:`Row` dict per algorithm, ``pareto`` skipped when
    it is not installed), ``paths`` (every planned path: algorithm, index, cells, planned metrics,
    the Pareto objective vector and the simulated summary) and ``wall_s``.
    """
    from planner.objectives import path_objectives
    from sim.experiments.pipeline import RunConfig, run_pipeline
    from sim.world.truth import resolve_world

    t0 = time.perf_counter()
    scenario = item.load()
    algorithms = tuple(a for a in config.algorithms if a != "pareto" or pareto_available())
    names = config.pareto_objectives(scenario.solar_criterion)
    if config.simulate and not simulator_available():
        raise InputError("the simulator cannot be imported; use --no-sim")
    world, world_seed = resolve_world(scenario, config.world, item.seed)
    run = RunConfig(algorithms, {"pareto": {"objectives": names, "epsilon": config.epsilon}},
                    corner_cutting=config.corner_cutting, simulate=config.simulate, world=world,
                    world_seed=world_seed)
    outcome = run_pipeline(scenario, run)
    problem = outcome.problem
    front = any(r.algorithm == "pareto" and r.found for r in outcome.results)
    paths: list[dict[str, Any]] = []
    rows: list[Row] = []
    for r in outcome.results:
        comps = outcome.comparisons_of(r.algorithm)
        for k, p in enumerate(r.paths):
            vec = path_objectives(np.asarray(p.cells, dtype=np.int64), problem.tables, names,
                                  problem.width) if front else None
            entry: dict[str, Any] = {"algorithm": r.algorithm, "path_index": k,
                                     "cells": [list(c) for c in p.cells], "planned": _planned(p),
                                     "objectives": None if vec is None else dict(zip(names, map(float, vec),
                                                                                     strict=True))}
            if comps:
                comp = comps[k]
                entry["simulated"] = {"outcome": comp.trace.outcome, "reason": comp.trace.reason,
                                      **comp.trace.summary(),
                                      "energy_rel_error": _finite(comp.energy_rel_error),
                                      "incidence_error": _finite(comp.incidence_error), **comp.world_dict()}
            paths.append(entry)
        rows.append(_row(item, r, outcome.judgements.get(r.algorithm), comps))
    return {"id": item.id, "rows": [asdict(x) for x in rows], "paths": paths,
            "wall_s": time.perf_counter() - t0}


def _planned(p: Any) -> dict[str, Any]:
    d = p.to_dict()
    d.pop("cells")
    return d


def _row(item: Item, r: Any, judged: Any, comps: list[Any]) -> Row:
    ps = list(r.paths)
    single = r.algorithm != "pareto"
    sim = bool(comps)
    world = any(c.true_cost is not None for c in comps)
    reached = [c for c in comps if c.trace.outcome == "reached"]
    return Row(
        item_id=item.id, scenario=item.scenario, seed=item.seed, sun_azimuth_deg=item.sun_azimuth_deg,
        algorithm=r.algorithm, found=r.found,
        steps=_best([p.steps for p in ps], min),
        length_m=_best([p.length_m for p in ps], min),
        mean_elevation=_best([p.mean_elevation for p in ps], min),
        solar_incidence=_best([p.solar_incidence for p in ps], max),
        energy_j=_best([p.energy_j for p in ps], min),
        climb_m=_best([p.climb_m for p in ps], min),
        expansions=int(r.expansions),
        front_size=None if single else len(ps),
        on_front=None if judged is None else judged.on_front,
        dominated_by=None if judged is None else len(judged.dominated_by),
        hypervolume_share=None if judged is None else _finite(judged.hypervolume_share),
        sim_outcome=";".join(c.trace.outcome for c in comps) if sim else None,
        sim_success=len(reached) / len(comps) if sim else None,
        sim_distance_m=_best([c.trace.distance_m for c in reached], min) if sim else None,
        sim_energy_j=_best([c.trace.electrical_energy_j for c in reached], min) if sim else None,
        sim_incidence=_best([_finite(c.trace.solar_incidence_distance) for c in reached], max) if sim else None,
        energy_rel_error=_mean([_finite(c.energy_rel_error) for c in comps]) if sim else None,
        incidence_error=_mean([_finite(c.incidence_error) for c in comps]) if sim else None,
        time_s=float(r.time_s),
        hazard_contacts=sum(int(c.trace.extras.get("hazard_contacts", 0)) for c in comps) if world else None,
        energy_rel_error_map=_mean([_finite(c.error_split[0]) for c in comps]) if world else None,
        energy_rel_error_model=_mean([_finite(c.error_split[1]) for c in comps]) if world else None,
    )


def results_path(out_dir: Path, config: SweepConfig) -> Path:
    """The JSONL results file of a configuration in ``out_dir``."""
    return Path(out_dir) / f"results-{config.fingerprint()[:12]}.jsonl"


def load_results(path: Path, config: SweepConfig) -> dict[str, dict[str, Any]]:
    """Finished records of ``path`` by item id (damaged lines and other configurations skipped)."""
    return read_results(path, config)[0]


def _valid_record(rec: Any) -> bool:
    """A record as :func:`run_item` writes it: an ``id``, ``rows`` (dicts with every :class:`Row`
    field, of that item) and ``paths``."""
    if not (isinstance(rec, dict) and isinstance(rec.get("id"), str) and isinstance(rec.get("rows"), list)
            and isinstance(rec.get("paths"), list)):
        return False
    names = {f.name for f in fields(Row)}
    return all(isinstance(r, dict) and names <= set(r) and r["item_id"] == rec["id"]
               and isinstance(r["algorithm"], str) for r in rec["rows"])


def read_results(path: Path, config: SweepConfig) -> tuple[dict[str, dict[str, Any]], int]:
    """Finished records of ``path`` by item id, and the number of damaged lines skipped.

    A line is damaged when it is not UTF-8, not JSON (a truncated last line of a killed run
    included), nested too deeply to parse, or not a record (:func:`_valid_record`); records of
    another configuration are skipped without counting.
    """
    out: dict[str, dict[str, Any]] = {}
    damaged = 0
    if not path.is_file():
        return out, damaged
    fp = config.fingerprint()
    with path.open("rb") as fh:
        for raw in fh:
            if not raw.strip():
                continue
            try:
                rec = json.loads(raw.decode("utf-8"))
            except (UnicodeDecodeError, ValueError, RecursionError):
                damaged += 1
                continue
            if isinstance(rec, dict) and rec.get("fingerprint") not in (None, fp):
                continue
            if not _valid_record(rec) or rec.get("fingerprint") != fp:
                damaged += 1
                continue
            out[rec["id"]] = rec
    return out, damaged
