"""Sweeps: a grid of scenarios x seeds x sun angles, every algorithm on each, resumable and parallel.

A sweep is described by a :class:`SweepSpec` (read from TOML by :func:`load_sweep`, or built in code
as ``rover reproduce`` does). It expands into :class:`Item` s, one per (scenario, seed, sun
azimuth); an item runs *every* algorithm on one prepared problem (the cost tables are built once,
the single paths can be judged against the Pareto front of the same problem, and identical cell
paths are simulated once) and yields one :class:`Row` per algorithm.

Results go to ``<out>/results-<fingerprint>.jsonl``: one JSON record per finished item, appended and
flushed as soon as the item finishes, in completion order. The fingerprint hashes everything that
changes an item's result (algorithms, simulation on/off, Pareto options, corner rule, and the
content of the planner, rover data, calibration, simulator and rover model files), not the grid: a
rerun, or a grown grid, skips the items already in the file; another configuration or another
version of the code writes another file. A truncated last line (a killed run) is ignored.

Items run in this process (one worker), over local processes (``concurrent.futures``, ``spawn``),
or on Ray (``backend="ray"``; imported lazily). Rows come back sorted by item id (natural order,
``paper-sim:2`` before ``paper-sim:10``) and then by the spec's algorithm order, so the rows are the
same whatever the backend and worker count; the wall-clock fields (:data:`WALL_CLOCK_FIELDS`) are
the only ones that differ and :meth:`Row.identity` leaves them out.

TOML format::

    name = "example"                      # optional
    algorithms = ["astar", "astar-norm", "astar-po", "pareto"]
    simulate = false                      # drive every distinct path in MuJoCo
    corner_cutting = false
    [pareto]                              # optional
    objectives = ["length", "climb"]      # default: length, energy, solar with a solar criterion,
    epsilon = 0.0                         #          else length, climb
    [[grid]]                              # one or more; or scenarios/seeds/sun_azimuth_deg at top level
    scenarios = ["paper-sim:0-79", "mars", "maps/site.toml"]   # A-B and A-B/S ranges for paper-sim
    seeds = [0, 1]                        # or a count: seeds = 2 means [0, 1]
    sun_azimuth_deg = [70, 250]           # optional; default: each scenario's own sun
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import math
import multiprocessing
import os
import re
import signal
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import InputError
from planner.tomlfile import read_toml

#: Version of the JSONL record layout (part of the fingerprint).
RECORD_VERSION = 1
#: Row fields that measure wall-clock time (they differ between runs; not part of the identity).
WALL_CLOCK_FIELDS = ("time_s",)
#: Backends of :func:`run_sweep`.
BACKENDS = ("local", "ray")
#: The message when the Ray backend is asked for and ray is missing.
RAY_MISSING = "the ray backend needs ray: pip install 'rover-pareto[cluster]'"

_RANGE = re.compile(r"paper-sim:(\d+)-(\d+)(?:/(\d+))?")


#: Files whose content decides an item's result (relative to the repository root): the planner,
#: its rover data and calibration, the physics, the ground-truth world, the experiments (pipeline,
#: comparison, sweep) and the rover model. A test checks that every module an item imports is covered.
INPUT_FILES = ("planner/*.py", "planner/data/*", "models/*.xml", "sim/physics/*.py", "sim/world/*.py",
               "sim/experiments/*.py")


def inputs_digest() -> str:
    """Hash of the :data:`INPUT_FILES`: a changed planner, calibration or simulator starts a new
    results file instead of mixing rows computed by two versions."""
    root = Path(__file__).resolve().parents[2]
    h = hashlib.sha256()
    for pattern in INPUT_FILES:
        for f in sorted(root.glob(pattern)):
            if f.is_file():
                h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


@dataclass(frozen=True)
class SweepConfig:
    """Everything that changes the result of an item (hashed into the results file's name).

    Attributes
    ----------
    algorithms
        Command-line names (:data:`planner.plan.ALGORITHMS`), in output order.
    simulate
        Drive every distinct planned path in MuJoCo.
    objectives
        Pareto objectives; empty: ``length, energy, solar`` for a scenario with a solar criterion,
        else ``length, climb`` (the paper's distance and elevation, elevation as additive climb).
    epsilon
        Pareto epsilon (0: exact front).
    corner_cutting
        Allow diagonal moves past a blocked side cell.
    """

    algorithms: tuple[str, ...]
    simulate: bool = False
    objectives: tuple[str, ...] = ()
    epsilon: float = 0.0
    corner_cutting: bool = False

    def fingerprint(self) -> str:
        """Hex digest of the configuration, :data:`RECORD_VERSION` and :func:`inputs_digest`."""
        doc = {"version": RECORD_VERSION, "inputs": inputs_digest(), **asdict(self)}
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()

    def pareto_objectives(self, solar_criterion: bool) -> tuple[str, ...]:
        """The objectives of the Pareto search on a scenario."""
        if self.objectives:
            return self.objectives
        return ("length", "energy", "solar") if solar_criterion else ("length", "climb")


@dataclass(frozen=True)
class Item:
    """One grid point: a scenario spec, an obstacle-layout seed and a sun azimuth (``None``: default)."""

    scenario: str
    seed: int
    sun_azimuth_deg: float | None = None

    @property
    def id(self) -> str:
        """Stable id, e.g. ``paper-sim:3|seed=0|sun=default`` or ``mars|seed=0|sun=250``."""
        sun = "default" if self.sun_azimuth_deg is None else f"{self.sun_azimuth_deg:g}"
        return f"{self.scenario}|seed={self.seed}|sun={sun}"

    def load(self) -> Any:
        """The :class:`planner.scenarios.Scenario` of this item."""
        from planner.scenarios import load_scenario

        return load_scenario(self.scenario, seed=self.seed, sun_azimuth_deg=self.sun_azimuth_deg)


@dataclass(frozen=True)
class SweepSpec:
    """A sweep: a name, the item configuration and the grid points."""

    name: str
    config: SweepConfig
    items: tuple[Item, ...]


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
    ``time_s`` is the search's wall-clock time.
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
    """

    rows: tuple[Row, ...]
    records: tuple[dict[str, Any], ...]
    computed: int
    reused: int
    results_path: Path
    notes: tuple[str, ...] = field(default_factory=tuple)


# ------------------------------------------------------------------------------------- spec


def natural_key(text: str) -> tuple[Any, ...]:
    """Sort key that orders the digit runs of ``text`` numerically."""
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", text))


def expand_scenarios(specs: Sequence[str]) -> list[str]:
    """Expand ``paper-sim:A-B`` ranges (inclusive; ``A-B/S`` takes every S-th) into ``paper-sim:K`` specs."""
    out: list[str] = []
    for s in specs:
        m = _RANGE.fullmatch(s)
        if m:
            a, b, step = int(m.group(1)), int(m.group(2)), int(m.group(3) or 1)
            if b < a or step < 1:
                raise InputError(f"empty scenario range {s!r}")
            out += [f"paper-sim:{k}" for k in range(a, b + 1, step)]
        else:
            out.append(s)
    return out


def pareto_available() -> bool:
    """Whether the Pareto search (``planner.mosearch``) is installed."""
    return importlib.util.find_spec("planner.mosearch") is not None


def simulator_available() -> bool:
    """Whether the MuJoCo episode runner (``sim.physics.episode``) is installed."""
    return importlib.util.find_spec("sim.physics.episode") is not None


def make_spec(
    name: str,
    grid: Sequence[tuple[Sequence[str], Sequence[int], Sequence[float | None]]],
    config: SweepConfig,
) -> SweepSpec:
    """Validate a configuration and expand a grid of (scenarios, seeds, sun azimuths) into items.

    Unknown algorithms or scenarios are an ``InputError``; repeated grid points are kept once.
    """
    from planner.plan import check_algorithms

    algorithms = tuple(check_algorithms(list(config.algorithms)))
    if not algorithms:
        raise InputError("a sweep needs at least one algorithm")
    if not (math.isfinite(config.epsilon) and config.epsilon >= 0):
        raise InputError(f"pareto epsilon must be a non-negative number, got {config.epsilon}")
    if config.simulate and not simulator_available():
        raise InputError("the simulator (sim.physics.episode) is not installed; use --no-sim")
    config = SweepConfig(algorithms, config.simulate, tuple(config.objectives), float(config.epsilon),
                         config.corner_cutting)
    items: dict[str, Item] = {}
    checked: set[str] = set()
    for scenarios, seeds, suns in grid:
        for sc in expand_scenarios(scenarios):
            if sc not in checked:  # unknown scenario or unreadable file: InputError now, not in a worker
                Item(sc, 0).load()
                checked.add(sc)
            for seed in seeds:
                for az in suns:
                    it = Item(sc, int(seed), None if az is None else float(az))
                    items.setdefault(it.id, it)
    if not items:
        raise InputError("the sweep's grid is empty")
    return SweepSpec(name, config, tuple(sorted(items.values(), key=lambda i: natural_key(i.id))))


def _list(value: Any, what: str, kind: type | tuple[type, ...], path: Path) -> list[Any]:
    if isinstance(value, kind) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, kind) and not isinstance(v, bool) for v in value):
        raise InputError(f"sweep file {path}: {what} must be a list of {getattr(kind, '__name__', 'numbers')}")
    return value


def _grid(table: dict[str, Any], path: Path, where: str) -> tuple[list[str], list[int], list[float | None]]:
    unknown = sorted(set(table) - {"scenarios", "seeds", "sun_azimuth_deg"})
    if unknown:
        raise InputError(f"sweep file {path}: unknown key(s) in {where}: {', '.join(unknown)}")
    if "scenarios" not in table:
        raise InputError(f"sweep file {path}: {where} needs 'scenarios'")
    scenarios = _list(table["scenarios"], "scenarios", str, path)
    base = path.parent
    scenarios = [str(base / s) if s.endswith((".toml", ".npz")) and not Path(s).is_absolute() else s
                 for s in scenarios]
    seeds_v = table.get("seeds", [0])
    if isinstance(seeds_v, int) and not isinstance(seeds_v, bool):
        if seeds_v < 1:
            raise InputError(f"sweep file {path}: seeds = N needs N >= 1")
        seeds = list(range(seeds_v))
    else:
        seeds = _list(seeds_v, "seeds", int, path)
    suns: list[float | None] = ([None] if "sun_azimuth_deg" not in table
                                else _list(table["sun_azimuth_deg"], "sun_azimuth_deg", (int, float), path))
    return scenarios, seeds, suns


def load_sweep(path: Path | str, simulate: bool | None = None) -> SweepSpec:
    """Read a sweep TOML file (see the module docstring); every problem is a one-line ``InputError``.

    ``simulate`` overrides the file's ``simulate`` key.
    """
    path = Path(path)
    doc = read_toml(path, "sweep file")
    grid_keys = {"scenarios", "seeds", "sun_azimuth_deg"}
    unknown = sorted(set(doc) - {"name", "algorithms", "simulate", "corner_cutting", "pareto", "grid"} - grid_keys)
    if unknown:
        raise InputError(f"sweep file {path}: unknown key(s) {', '.join(unknown)}")
    if "grid" in doc and grid_keys & set(doc):
        raise InputError(f"sweep file {path}: give either [[grid]] tables or top-level scenarios, not both")
    if "grid" in doc:
        if not isinstance(doc["grid"], list) or not all(isinstance(g, dict) for g in doc["grid"]):
            raise InputError(f"sweep file {path}: 'grid' must be an array of tables ([[grid]])")
        grid = [_grid(g, path, f"[[grid]] #{k + 1}") for k, g in enumerate(doc["grid"])]
    else:
        grid = [_grid({k: doc[k] for k in grid_keys if k in doc}, path, "the file")]
    if "algorithms" not in doc:
        raise InputError(f"sweep file {path}: 'algorithms' is missing")
    algorithms = _list(doc["algorithms"], "algorithms", str, path)
    pareto = doc.get("pareto", {})
    if not isinstance(pareto, dict) or set(pareto) - {"objectives", "epsilon"}:
        raise InputError(f"sweep file {path}: [pareto] takes only 'objectives' and 'epsilon'")
    objectives = _list(pareto.get("objectives", []), "pareto objectives", str, path)
    epsilon = pareto.get("epsilon", 0.0)
    for key in ("simulate", "corner_cutting"):
        if key in doc and not isinstance(doc[key], bool):
            raise InputError(f"sweep file {path}: {key} must be true or false")
    if not isinstance(epsilon, int | float) or isinstance(epsilon, bool):
        raise InputError(f"sweep file {path}: pareto epsilon must be a number")
    config = SweepConfig(
        algorithms=tuple(algorithms),
        simulate=bool(doc.get("simulate", False)) if simulate is None else simulate,
        objectives=tuple(objectives), epsilon=float(epsilon),
        corner_cutting=bool(doc.get("corner_cutting", False)),
    )
    name = doc.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise InputError(f"sweep file {path}: name must be a non-empty string")
    return make_spec(name, grid, config)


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
    from planner.pareto import judge_results
    from planner.plan import plan_all, prepare

    t0 = time.perf_counter()
    scenario = item.load()
    algorithms = [a for a in config.algorithms if a != "pareto" or pareto_available()]
    names = config.pareto_objectives(scenario.solar_criterion)
    options = {"pareto": {"objectives": names, "epsilon": config.epsilon}}
    problem = prepare(scenario, config.corner_cutting)
    results = plan_all(problem, algorithms, options)
    front = next((r for r in results if r.algorithm == "pareto" and r.found), None)
    judgements = judge_results(problem, results)

    simulate = _simulator() if config.simulate else None
    episodes: dict[tuple[tuple[int, int], ...], Any] = {}
    paths: list[dict[str, Any]] = []
    rows: list[Row] = []
    for r in results:
        comps = []
        for k, p in enumerate(r.paths):
            cells = np.asarray(p.cells, dtype=np.int64)
            vec = path_objectives(cells, problem.tables, names, problem.width) if front is not None else None
            entry: dict[str, Any] = {"algorithm": r.algorithm, "path_index": k,
                                     "cells": [list(c) for c in p.cells], "planned": _planned(p),
                                     "objectives": None if vec is None else dict(zip(names, map(float, vec),
                                                                                     strict=True))}
            if simulate is not None:
                if p.cells not in episodes:
                    episodes[p.cells] = simulate(scenario, cells, r.algorithm, k)
                from sim.experiments.compare import Comparison

                comp = Comparison(r.algorithm, k, p, episodes[p.cells])
                comps.append(comp)
                entry["simulated"] = {"outcome": comp.trace.outcome, "reason": comp.trace.reason,
                                      **comp.trace.summary(),
                                      "energy_rel_error": _finite(comp.energy_rel_error),
                                      "incidence_error": _finite(comp.incidence_error)}
            paths.append(entry)
        rows.append(_row(item, r, judgements.get(r.algorithm), comps))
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
    )


def _simulator() -> Callable[[Any, np.ndarray, str, int], Any]:
    """``simulate(scenario, cells, algorithm, path_index) -> EpisodeTrace`` (looked up lazily)."""
    try:
        from sim.physics.episode import run_episode
    except ImportError as exc:
        raise InputError(f"the simulator cannot be imported ({exc}); use --no-sim") from None

    def simulate(scenario: Any, cells: np.ndarray, algorithm: str, path_index: int) -> Any:
        return run_episode(scenario, cells, algorithm=algorithm, path_index=path_index)

    return simulate


# ------------------------------------------------------------------------------------- results file


def results_path(out_dir: Path, config: SweepConfig) -> Path:
    """The JSONL results file of a configuration in ``out_dir``."""
    return Path(out_dir) / f"results-{config.fingerprint()[:12]}.jsonl"


def load_results(path: Path, config: SweepConfig) -> dict[str, dict[str, Any]]:
    """Finished records of ``path`` by item id (unreadable lines and other configurations skipped)."""
    out: dict[str, dict[str, Any]] = {}
    if not path.is_file():
        return out
    fp = config.fingerprint()
    with path.open() as fh:
        for line in fh:
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(rec, dict) and rec.get("fingerprint") == fp and "id" in rec:
                out[rec["id"]] = rec
    return out


def _schedule_key(item: Item) -> tuple[Any, ...]:
    """Order of computation: big grids first (keeps the workers busy to the end), then ``paper-sim``
    layout by layout (``paper-sim:0, 10, ..., 70, 1, 11, ...``) so that a partial run covers every
    terrain; the rows are sorted by id afterwards whatever this order."""
    m = re.fullmatch(r"paper-sim:(\d+)", item.scenario)
    k = int(m.group(1)) if m else 0
    return (item.scenario != "mars", k % 10, k // 10, natural_key(item.id))


# ------------------------------------------------------------------------------------- backends


def _work(item: Item, config: SweepConfig) -> dict[str, Any]:
    return run_item(item, config)


def _ignore_sigint() -> None:
    """Worker initializer: Ctrl-C goes to the parent, which stops the workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_local(items: list[Item], config: SweepConfig, workers: int) -> Iterator[dict[str, Any]]:
    if workers == 1:
        for it in items:
            yield run_item(it, config)
        return
    ex = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_ignore_sigint)
    pending = {ex.submit(_work, it, config) for it in items}
    try:
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=lambda f: natural_key(f.result()["id"])):
                yield fut.result()
    except BaseException:
        for fut in pending:
            fut.cancel()
        for proc in list(getattr(ex, "_processes", {}).values()):  # stop items still running
            proc.terminate()
        ex.shutdown(wait=False, cancel_futures=True)
        raise
    ex.shutdown(wait=True)


def _require_ray() -> Any:
    """The ``ray`` module, or the one-line ``InputError`` :data:`RAY_MISSING`."""
    try:
        import ray
    except ImportError:
        raise InputError(RAY_MISSING) from None
    return ray


def _run_ray(items: list[Item], config: SweepConfig, workers: int, address: str | None) -> Iterator[dict[str, Any]]:
    ray = _require_ray()
    started = False
    if not ray.is_initialized():
        try:
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        except ConnectionError as exc:
            raise InputError(f"cannot connect to the Ray cluster at {address}: {exc}") from None
        started = True
    remote = ray.remote(num_cpus=1)(_work)
    pending = [remote.remote(it, config) for it in items]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()


def run_sweep(
    spec: SweepSpec,
    out_dir: Path | str,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    progress: Callable[[int, int, str | None], None] | None = None,
    time_limit_s: float | None = None,
) -> SweepOutcome:
    """Run the items of ``spec`` not yet in the results file; see the module docstring.

    Parameters
    ----------
    spec
        The sweep.
    out_dir
        Folder of the results file (created; ``InputError`` when it cannot be written).
    workers
        Local processes, or Ray CPUs of a local Ray instance (``1`` with ``local``: this process).
    backend
        ``local`` or ``ray``.
    address
        Ray cluster address (``ray`` backend; default: start a local instance).
    progress
        Called as ``progress(done, total, item_id)`` once before the first item (``item_id`` is
        ``None``) and after every finished one; an exception it raises (e.g. ``KeyboardInterrupt``)
        stops the sweep with the finished items kept.
    time_limit_s
        Stop after the first item that finishes past this many seconds (items still running are
        abandoned); the outcome then holds the finished items only and says so in ``notes``.

    Returns
    -------
    SweepOutcome
    """
    from sim.experiments.runfiles import ensure_log_dir

    if backend not in BACKENDS:
        raise InputError(f"unknown backend {backend!r} (choose from {', '.join(BACKENDS)})")
    if int(workers) < 1:
        raise InputError(f"workers must be at least 1, got {workers}")
    if address and backend != "ray":
        raise InputError("--address needs --backend ray")
    if backend == "ray":
        _require_ray()
    out = ensure_log_dir(Path(out_dir))
    path = results_path(out, spec.config)
    fp = spec.config.fingerprint()
    wanted = {it.id for it in spec.items}
    done = {k: v for k, v in load_results(path, spec.config).items() if k in wanted}
    reused = len(done)
    todo = sorted((it for it in spec.items if it.id not in done), key=_schedule_key)
    total = len(spec.items)
    notes = [] if "pareto" not in spec.config.algorithms or pareto_available() else \
        ["pareto skipped: planner.mosearch is not installed"]
    if progress:
        progress(len(done), total, None)
    t_start = time.monotonic()
    computed = 0
    if todo:
        runner = (_run_local(todo, spec.config, int(workers)) if backend == "local"
                  else _run_ray(todo, spec.config, int(workers), address))
        try:
            with path.open("a+") as fh:
                fh.seek(0, os.SEEK_END)
                if fh.tell() > 0:
                    fh.seek(fh.tell() - 1)
                    if fh.read(1) != "\n":  # a killed run left half a line
                        fh.write("\n")
                for rec in runner:
                    fh.write(json.dumps({"fingerprint": fp, **rec}, allow_nan=False) + "\n")
                    fh.flush()
                    os.fsync(fh.fileno())
                    done[rec["id"]] = rec
                    computed += 1
                    if progress:
                        progress(len(done), total, rec["id"])
                    if time_limit_s is not None and time.monotonic() - t_start > time_limit_s:
                        break
        except OSError as exc:
            raise InputError(f"results file {path} cannot be written: {exc.strerror}") from None
        finally:
            close = getattr(runner, "close", None)
            if close:
                close()
    if len(done) < total:
        notes.append(f"partial: stopped at the time limit with {len(done)} of {total} items "
                     f"(missing: {', '.join(sorted(wanted - set(done), key=natural_key))})")
    records = tuple(sorted((done[i] for i in wanted if i in done), key=lambda r: natural_key(r["id"])))
    order = {a: k for k, a in enumerate(spec.config.algorithms)}
    rows = tuple(Row.from_dict(r) for rec in records
                 for r in sorted(rec["rows"], key=lambda r: order.get(r["algorithm"], len(order))))
    return SweepOutcome(rows, records, computed, reused, path, tuple(notes))
