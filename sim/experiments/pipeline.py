"""The one run pipeline: plan with the algorithms -> simulate each distinct path once -> compare.

``rover run``, every item of ``rover sweep`` and ``rover reproduce`` call :func:`run_pipeline`. It
knows nothing of the command line: progress and results flow out through a :class:`RunObserver`
(the command line prints and writes the JSON and the recording from it; the sweep stores the
outcome), and the whole run comes back as a :class:`RunOutcome`.

Identical cell paths from different algorithms are simulated once (MuJoCo is deterministic) and
the episode is relabelled for each; with ``jobs > 1`` the episodes run in worker processes and are
taken in plan order, so nothing depends on ``jobs``. An exception (Ctrl-C included) stops the
workers and propagates; what the observer received until then is all that was computed.

MuJoCo (:mod:`sim.physics.episode`) and the ground-truth world (:mod:`sim.world`, with scipy) are
imported when a run simulates or draws a world, not with this module: a planning-only run (a
``--no-sim`` sweep item) does without them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.costmap import Costmap
from planner.objectives import PathMetrics, path_metrics
from planner.pareto import Judgement, judge_results
from planner.plan import PlanResult, SearchProblem, check_algorithms, plan_all, prepare
from planner.scenarios import Scenario
from sim.experiments.compare import Comparison
from sim.experiments.workers import EpisodePool, guarded_plan_all
from sim.physics.trace import EpisodeTrace

if TYPE_CHECKING:  # imported where a run needs them (see the module docstring)
    from sim.physics.episode import EpisodeConfig
    from sim.world.sensing import RangeSensor
    from sim.world.truth import GroundTruth, WorldParams


def _default_sensor() -> RangeSensor:
    from sim.world.sensing import RangeSensor

    return RangeSensor()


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
    world, world_seed
        The world the rover drives: ``None`` or model ``map`` -- the planner's map itself; model
        ``rough`` -- a ground truth drawn from the seed (:func:`sim.world.truth.build_ground_truth`):
        the planner still plans on the map, the rover drives the truth.
    replan, sensor
        In a ``rough`` world the rover senses the truth with ``sensor`` and, with ``replan``,
        replans when its belief invalidates the path (:mod:`sim.physics.navigator`); without
        ``replan`` it drives its plan blind (the belief is still recorded).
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
    world: WorldParams | None = None
    world_seed: int = 0
    replan: bool = True
    sensor: RangeSensor = field(default_factory=_default_sensor)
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

    def world_built(self, truth: GroundTruth) -> None:
        """The ground truth was drawn (only for a ``rough`` world, before planning)."""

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
    truth: GroundTruth | None = None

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
    truth = None
    if config.world is not None and config.world.model == "rough":
        from sim.world.truth import build_ground_truth

        truth = build_ground_truth(scenario, config.world, config.world_seed)
        observer.world_built(truth)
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
        comparisons = _simulate(scenario, results, config, observer, truth)
    return RunOutcome(problem, tuple(results), judgements, tuple(comparisons), truth)


def world_summary(truth: GroundTruth) -> dict[str, Any]:
    """The ``world`` object of ``rover.run/1`` for a ground-truth world."""
    from sim.world.rocks import hazard_rocks_per_100m2

    p = truth.params
    rk = truth.rocks
    return {"model": p.model, "seed": truth.seed, "dem_error_rms_m": p.dem_error_rms_m,
            "dem_error_corr_m": p.dem_error_corr_m, "roughness_rms_m": p.roughness_rms_m, "rock_k": p.rock_k,
            "min_rock_diameter_m": p.min_rock_diameter_m, "vertex_spacing_m": truth.spacing_m,
            "hidden_rocks": int(len(rk.diameter_m)), "hazard_rocks": int(np.count_nonzero(rk.hazard)),
            "step_limit_m": truth.step_limit_m,
            "hazard_rocks_per_100m2": hazard_rocks_per_100m2(truth)}


def omniscient_plan(scenario: Scenario, truth: GroundTruth, true_map: Costmap, algorithm: str,
                    config: RunConfig) -> dict[str, Any]:
    """The algorithm's plan on the full ground truth (every hazard cell blocked, the true slopes and
    elevation of ``true_map``, :func:`true_costmap`): what it would have planned knowing everything,
    so the cost of not knowing is a number."""
    from planner.replan import plan_with_obstacles
    from sim.world.rocks import hazard_cells

    mask = ~true_map.passable | hazard_cells(truth)
    options = {k: v for k, v in config.options.get(algorithm, {}).items() if k != "cost"}
    res = plan_with_obstacles(scenario, algorithm, mask, true_map.elevation_m,
                              corner_cutting=config.corner_cutting, **options)
    m = res.metrics
    return {"found": res.found, "reason": res.reason, "cells": np.asarray(res.cells).tolist(),
            "length_m": None if m is None else m.length_m, "energy_j": None if m is None else m.energy_j}


def true_costmap(scenario: Scenario, truth: GroundTruth) -> Costmap:
    """The map's cells with the ground truth's elevation at their centres (for ``true_cost``)."""
    from sim.world.truth import truth_elevation_cells

    cm = scenario.costmap
    return Costmap(cm.cell_size_m, cm.obstacle, truth_elevation_cells(truth), cm.max_slope_deg)


def _simulate(scenario: Scenario, results: list[PlanResult], config: RunConfig,
              observer: RunObserver, truth: GroundTruth | None) -> list[Comparison]:
    from sim.physics.episode import EpisodeConfig
    from sim.physics.navigator import NavigationConfig

    todo = [(r.algorithm, k, p) for r in results
            for k, p in enumerate(r.paths if config.max_paths is None else r.paths[: config.max_paths])]
    episode = config.episode or EpisodeConfig()
    true_map = true_costmap(scenario, truth) if truth is not None else None
    omniscient = {r.algorithm: omniscient_plan(scenario, truth, true_map, r.algorithm, config) for r in results
                  if truth is not None and true_map is not None and r.found}

    def key(alg: str, p: PathMetrics) -> tuple[Any, str]:
        # identical cell paths drive identically in the map's world; in a ground truth the
        # algorithm replans, so there a path is simulated once per algorithm
        return p.cells, alg if truth is not None else ""

    pool = EpisodePool(min(config.jobs, len({key(alg, p) for alg, _, p in todo})))
    comparisons: list[Comparison] = []
    try:
        for alg, k, p in todo:
            navigation = None if truth is None else NavigationConfig(
                alg, dict(config.options.get(alg, {})), replan=config.replan, sensor=config.sensor)
            job = (scenario, np.array(p.cells), alg, k, episode, config.model_path, truth, navigation)
            pool.submit(key(alg, p), job)
        done: dict[Any, EpisodeTrace] = {}
        for index, (alg, k, p) in enumerate(todo):
            trace = done.get(key(alg, p))
            if trace is None:
                observer.simulating(alg, k, p)
                trace = done[key(alg, p)] = pool.result(key(alg, p))
            else:
                trace = relabel(trace, alg, k)
            true_cost = None if true_map is None else path_metrics(
                np.array(p.cells), true_map, scenario.rover, scenario.sun, scenario.gravity_mps2)
            comparisons.append(Comparison(alg, k, p, trace, true_cost, omniscient.get(alg)))
            observer.simulated(index, comparisons[-1])
        pool.close()
    finally:
        pool.close(terminate=True)
    return comparisons
