"""A sweep's description: the configuration that decides results, the grid of items, the TOML file."""

from __future__ import annotations

import hashlib
import importlib.util
import json
import math
import re
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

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

#: Most items a sweep may have (a bigger grid is refused before it is expanded).
MAX_ITEMS = 100_000
#: A sweep's name: it names the default output folder ``logs/sweep-<name>``, so no path separators.
NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")

_RANGE = re.compile(r"paper-sim:(\d+)-(\d+)(?:/(\d+))?")


#: Files whose content decides an item's result (relative to the repository root): the planner,
#: its rover data and calibration, the physics, the ground-truth world, the experiments (pipeline,
#: comparison, sweep) and the rover model. A test checks that every module an item imports is covered.
INPUT_FILES = ("planner/**/*.py", "planner/data/*", "models/*.xml", "sim/physics/**/*.py", "sim/world/**/*.py",
               "sim/experiments/**/*.py")



#: The repository root (or ``site-packages``): the folder holding ``planner/`` and ``sim/``.
_ROOT = Path(__file__).resolve().parents[3]
#: The last digest and the (name, size, mtime) of every file it hashed.
_digest_cache: dict[str, Any] = {"stamp": None, "digest": ""}


def input_files() -> list[Path]:
    """The files :func:`inputs_digest` hashes (every match of :data:`INPUT_FILES`, in hash order)."""
    return [f for pattern in INPUT_FILES for f in sorted(_ROOT.glob(pattern)) if f.is_file()]


def inputs_digest() -> str:
    """Hash of the :data:`INPUT_FILES`: a changed planner, calibration or simulator starts a new
    results file instead of mixing rows computed by two versions.

    The files are read again only when one of them changed size or modification time (or a file
    came or went) since the last call in this process."""
    files = input_files()
    stamp = tuple((f.as_posix(), st.st_size, st.st_mtime_ns) for f in files for st in (f.stat(),))
    if stamp != _digest_cache["stamp"]:
        h = hashlib.sha256()
        for f in files:
            h.update(f.relative_to(_ROOT).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
        _digest_cache.update(stamp=stamp, digest=h.hexdigest())
    return _digest_cache["digest"]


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
    world
        ``map`` (the rover drives the planner's map) or ``rough`` (a ground truth per item, drawn
        from the item's seed: every algorithm of an item drives the same hidden world).
    """

    algorithms: tuple[str, ...]
    simulate: bool = False
    objectives: tuple[str, ...] = ()
    epsilon: float = 0.0
    corner_cutting: bool = False
    world: str = "map"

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

    @classmethod
    def from_id(cls, item_id: str) -> Item:
        """The item whose :attr:`id` is ``item_id`` (the inverse of :attr:`id`)."""
        scenario, seed, sun = item_id.rsplit("|", 2)
        azimuth = sun.removeprefix("sun=")
        return cls(scenario, int(seed.removeprefix("seed=")), None if azimuth == "default" else float(azimuth))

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
            if (b - a) // step + 1 > MAX_ITEMS:
                raise InputError(f"scenario range {s!r} has more than {MAX_ITEMS} scenarios")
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
    if config.world not in ("map", "rough"):
        raise InputError(f"world must be 'map' or 'rough', got {config.world!r}")
    config = SweepConfig(algorithms, config.simulate, tuple(config.objectives), float(config.epsilon),
                         config.corner_cutting, config.world)
    check_name(name)
    count = 0
    for scenarios, seeds, suns in grid:
        count += len(expand_scenarios(scenarios)) * len(seeds) * len(suns)
        if count > MAX_ITEMS:
            raise InputError(f"the sweep's grid has more than {MAX_ITEMS} items (scenarios x seeds x sun "
                             "azimuths); split it into several sweeps")
    from planner.scenarios import builtin_scenario

    items: dict[str, Item] = {}
    checked: set[str] = set()
    for scenarios, seeds, suns in grid:
        for sc in expand_scenarios(scenarios):
            if sc not in checked:  # unknown scenario or unreadable file: InputError now, not in a worker
                if not builtin_scenario(sc):  # a built-in's name is its check: its terrain is built
                    Item(sc, 0).load()  # by the item, in a worker (80 of them take 0.3 s here)
                checked.add(sc)
            for seed in seeds:
                for az in suns:
                    it = Item(sc, int(seed), None if az is None else float(az))
                    items.setdefault(it.id, it)
    if not items:
        raise InputError("the sweep's grid is empty")
    return SweepSpec(name, config, tuple(sorted(items.values(), key=lambda i: natural_key(i.id))))


def check_name(name: Any) -> str:
    """A sweep name is a file-name-safe word (:data:`NAME_RE`): it becomes the folder ``sweep-<name>``,
    and a sweep file may come from someone else (``/../..`` must not write outside the logs)."""
    if not isinstance(name, str) or not NAME_RE.fullmatch(name):
        raise InputError(f"sweep name {name!r} must be 1-100 letters, digits, '.', '_' or '-' "
                         "(starting with a letter or digit)")
    return name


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
        if seeds_v > MAX_ITEMS:
            raise InputError(f"sweep file {path}: seeds = {seeds_v} is more than the {MAX_ITEMS} items a sweep "
                             "may have")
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
    unknown = sorted(set(doc) - {"name", "algorithms", "simulate", "corner_cutting", "pareto", "grid", "world"}
                     - grid_keys)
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
        world=doc.get("world", "map") if isinstance(doc.get("world", "map"), str) else repr(doc.get("world")),
    )
    name = doc.get("name", re.sub(r"[^A-Za-z0-9._-]+", "-", path.stem).strip("-.") or "sweep")
    try:
        check_name(name)
    except InputError as exc:
        raise InputError(f"sweep file {path}: {exc}") from None
    return make_spec(name, grid, config)

