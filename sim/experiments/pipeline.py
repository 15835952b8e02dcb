"""The one run pipeline: plan with the algorithms -> simulate each distinct path once -> compare.

``rover run``, every item of ``rover sweep`` and ``rover reproduce`` call :func:`run_pipeline`. It
knows nothing of the command line: progress and results flow out through a :class:`RunObserver`
(the command line prints and writes the JSON and the recording from it; the sweep stores the
outcome), and the whole run comes back as a :class:`RunOutcome`.

Identical cell paths from different algorithms are simulated once (MuJoCo is deterministic) and
the episode is relabelled for each; with ``jobs > 1`` the episodes run in worker processes and are
taken in plan order, so nothing depends on ``jobs``. An exception (Ctrl-C included) stops the
workers and propagates; what the observer received until then is all that was computed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.objectives import PathMetrics
from planner.pareto import Judgement, judge_results
from planner.plan import PlanResult, SearchProblem, check_algorithms, plan_all, prepare
from planner.scenarios import Scenario
from sim.experiments.compare import Comparison
from sim.experiments.workers import EpisodePool, guarded_plan_all
from sim.physics.episode import EpisodeConfig
from sim.physics.trace import EpisodeTrace


@dataclass(frozen=True)
class RunConfig:
    """What to run on a scenario.

    Attributes
    ----------
    algorithms
        Command-line names (:data:`planner.plan.ALGORITHMS`), in output order.
    options
        Search options per algorithm (e.g. ``{"pareto": {"objectives": ..., "epsilon": ...}}``).
    corner_cutting
        Allow diagonal moves past a blocked side cell.
    simulate
        Drive the planned paths in MuJoCo (``False``: plan and judge only).
    max_paths
        Simulate at most this many paths per algorithm (``None``: all).
    judge
        Judge the single paths against the Pareto front (when ``pareto`` ran).
    episode
        Episode settings (``None``: the defaults).
    model_path
        Rover MJCF model (``None``: ``models/rover.xml``).
    jobs
        Episodes simulated in parallel (worker processes when above 1).
    guard_searches
        Run each search in a child process (:func:`sim.experiments.workers.guarded_plan_all`):
        Ctrl-C is answered at once, with the finished searches kept.
    search_time_limit_s
        Stop a search after this many seconds (implies ``guard_searches``): a result without
        paths whose ``extra["error"]`` says so.
    """

    algorithms: tuple[str, ...]
    options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    corner_cutting: bool = False
    simulate: bool = True
    max_paths: int | None = None
    judge: bool = True
    episode: EpisodeConfig | None = None
    model_path: Path | None = None
    jobs: int = 1
    guard_searches: bool = False
    search_time_limit_s: float | None = None

    def __post_init__(self) -> None:
        from planner.errors import InputError

        if self.max_paths is not None and self.max_paths < 1:
            raise InputError(f"--max-paths must be at least 1, got {self.max_paths}")
        if self.jobs < 1:
            raise InputError(f"--jobs must be at least 1, got {self.jobs}")


class RunObserver:
    """Receives a run's progress; every method is a no-op here, override what you need."""

    def planned(self, problem: SearchProblem, results: list[PlanResult]) -> None:
        """Every algorithm has planned (before any simulation)."""

    def simulating(self, algorithm: str, path_index: int, path: PathMetrics) -> None:
        """An episode is about to be waited for (not called for a path already simulated)."""

    def simulated(self, index: int, comparison: Comparison) -> None:
        """Episode ``index`` (plan order over all algorithms' paths) is done."""


@dataclass(frozen=True)
class RunOutcome:
    """A finished run: the prepared problem, the plans, their judgements and the episodes."""

    problem: SearchProblem
    results: tuple[PlanResult, ...]
    judgements: Mapping[str, Judgement]
    comparisons: tuple[Comparison, ...]

    @property
    def scenario(self) -> Scenario:
        """The scenario the run planned on."""
        return self.problem.scenario

    def comparisons_of(self, algorithm: str) -> list[Comparison]:
        """The episodes of one algorithm's paths, in path order."""
        return [c for c in self.comparisons if c.algorithm == algorithm]


def relabel(trace: EpisodeTrace, algorithm: str, path_index: int) -> EpisodeTrace:
    """The same episode under another algorithm's label."""
    return dataclasses.replace(trace, algorithm=algorithm, path_index=path_index)


def run_pipeline(scenario: Scenario, config: RunConfig, observer: RunObserver | None = None) -> RunOutcome:
    """Plan, simulate every distinct path once and compare; see the module docstring.

    Parameters
    ----------
    scenario
        The scenario.
    config
        What to run.
    observer
        Receives the plans and each finished episode as they come.

    Returns
    -------
    RunOutcome

    Raises
    ------
    planner.errors.InputError
        An unknown algorithm or option (a bad ``max_paths`` or ``jobs`` already in :class:`RunConfig`).
    """
    observer = observer or RunObserver()
    algorithms = check_algorithms(list(config.algorithms))
    problem = prepare(scenario, config.corner_cutting)
    options = {k: dict(v) for k, v in config.options.items()}
    if config.guard_searches or config.search_time_limit_s is not None:
        results = guarded_plan_all(problem, algorithms, options, config.search_time_limit_s)
    else:
        results = plan_all(problem, algorithms, options)
    judgements = judge_results(problem, results) if config.judge else {}
    observer.planned(problem, results)
    comparisons: list[Comparison] = []
    if config.simulate:
        comparisons = _simulate(scenario, results, config, observer)
    return RunOutcome(problem, tuple(results), judgements, tuple(comparisons))


def _simulate(scenario: Scenario, results: list[PlanResult], config: RunConfig,
              observer: RunObserver) -> list[Comparison]:
    todo = [(r.algorithm, k, p) for r in results
            for k, p in enumerate(r.paths if config.max_paths is None else r.paths[: config.max_paths])]
    episode = config.episode or EpisodeConfig()
    distinct = {p.cells for _, _, p in todo}
    pool = EpisodePool(min(config.jobs, len(distinct)))
    comparisons: list[Comparison] = []
    try:
        for alg, k, p in todo:
            pool.submit(p.cells, (scenario, np.array(p.cells), alg, k, episode, config.model_path))
        done: dict[tuple[tuple[int, int], ...], EpisodeTrace] = {}
        for index, (alg, k, p) in enumerate(todo):
            trace = done.get(p.cells)
            if trace is None:
                observer.simulating(alg, k, p)
                trace = done[p.cells] = pool.result(p.cells)
            else:
                trace = relabel(trace, alg, k)
            comparisons.append(Comparison(alg, k, p, trace))
            observer.simulated(index, comparisons[-1])
        pool.close()
    finally:
        pool.close(terminate=True)
    return comparisons
