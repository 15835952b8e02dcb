"""The sweep of ``rover reproduce``: the paper's two experiments, environments, algorithms."""

from __future__ import annotations

from collections.abc import Sequence

from planner.errors import InputError
from sim.experiments.sweep import SweepConfig, SweepSpec, make_spec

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
    algorithms: Sequence[str] = ALGORITHMS, mars: bool = True, world: str = "map",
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
    world
        ``map`` or ``rough`` (every algorithm drives the same hidden world per item).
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
    return make_spec("reproduce", grid, SweepConfig(tuple(algorithms), simulate=simulate, world=world))


def parse_environments(text: str) -> list[int]:
    """Parse ``0-79``, ``0,10,20`` or ``0-79/10`` (every 10th) into paper-sim indices; each part may
    be written with its scenario prefix (``paper-sim:0-9``)."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip().removeprefix("paper-sim:")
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

