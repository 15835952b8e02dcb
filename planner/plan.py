"""One entry point for every planner: ``plan(scenario, algorithm) -> PlanResult``.

Each algorithm is a function ``search(problem, **options) -> SearchOutput`` registered in
:data:`ALGORITHMS` under its command-line name and imported lazily. ``astar`` takes
``cost="length"`` (default: textbook A*), ``"energy"`` (turns included, on the heading lattice),
``"climb"`` or ``"solar"`` (:mod:`planner.min_cost`); ``pareto`` takes ``objectives``,
``epsilon``, ``heading`` ... (:func:`planner.mosearch.search`). A search times itself
(``time_s`` covers the search alone: no file loading, no table building, no JIT compilation).
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Callable
from typing import Any

from planner.errors import InputError
from planner.objectives import path_metrics
from planner.problem import PlanResult, SearchOutput, SearchProblem, prepare
from planner.scenarios import Scenario

__all__ = ["ALGORITHMS", "SINGLE_PATH_ALGORITHMS", "PlanResult", "SearchOutput", "SearchProblem",
           "check_algorithms", "plan", "plan_all", "prepare", "resolve"]

log = logging.getLogger(__name__)

#: Command-line name -> "module:function" of each search.
ALGORITHMS: dict[str, str] = {
    "astar": "planner.min_cost:search",
    "astar-norm": "planner.astar_po:search_norm",
    "astar-po": "planner.astar_po:search_po",
    "astar-po-matlab": "planner.astar_po:search_po_matlab",
    "pareto": "planner.mosearch:search",
}

#: Algorithms that return a single path (judged against a Pareto front when one is computed).
SINGLE_PATH_ALGORITHMS = ("astar", "astar-norm", "astar-po", "astar-po-matlab")


def check_algorithms(names: list[str]) -> list[str]:
    """Validate algorithm names against :data:`ALGORITHMS`, keeping order and dropping repeats.

    Raises
    ------
    InputError
        Naming the first unknown algorithm and the known ones.
    """
    out: list[str] = []
    for name in names:
        if name not in ALGORITHMS:
            raise InputError(f"unknown algorithm {name!r} (choose from {', '.join(ALGORITHMS)})")
        if name not in out:
            out.append(name)
    return out


def resolve(algorithm: str) -> Callable[..., SearchOutput]:
    """The search function registered under ``algorithm``."""
    check_algorithms([algorithm])
    module, func = ALGORITHMS[algorithm].split(":")
    return getattr(importlib.import_module(module), func)


def plan(
    scenario: Scenario | SearchProblem,
    algorithm: str,
    corner_cutting: bool = False,
    **options: Any,
) -> PlanResult:
    """Plan on a scenario with one algorithm.

    Parameters
    ----------
    scenario
        The scenario, or a :class:`SearchProblem` already prepared from one.
    algorithm
        A name from :data:`ALGORITHMS`.
    corner_cutting
        Allow diagonal moves past a blocked side cell (ignored for a prepared problem).
    **options
        Passed to the search (e.g. ``cost`` for ``astar``, ``objectives`` and ``epsilon`` for
        ``pareto``); an option the search does not accept is an ``InputError``.

    Returns
    -------
    PlanResult
        ``found`` is False when the goal is unreachable.
    """
    search = resolve(algorithm)
    problem = scenario if isinstance(scenario, SearchProblem) else prepare(scenario, corner_cutting)
    try:
        out = search(problem, **options)
    except TypeError as exc:
        if "unexpected keyword" in str(exc):
            raise InputError(f"algorithm {algorithm!r} does not take option(s) {sorted(options)}") from None
        raise
    sc = problem.scenario
    metrics = tuple(path_metrics(p, sc.costmap, sc.rover, sc.sun, sc.gravity_mps2) for p in out.paths)
    log.debug("%s: %d path(s), %d expansions, %.4f s", algorithm, len(metrics), out.expansions, out.time_s)
    return PlanResult(algorithm, bool(metrics), out.expansions, out.time_s, metrics, dict(out.extra))


def plan_all(
    problem: SearchProblem, algorithms: list[str], options: dict[str, dict[str, Any]] | None = None
) -> list[PlanResult]:
    """Run several algorithms on one prepared problem, in order.

    A search that stops at its memory bound (:class:`planner.errors.FrontTooLarge`) or at its time
    limit (:class:`planner.errors.SearchStopped`) does not discard the others: it becomes a result
    without paths whose ``extra["error"]`` is the message (and, when stopped, ``extra["stopped"]``
    the reason: ``"time limit"`` or ``"stopped"``, with the expansions made).
    """
    from planner.errors import FrontTooLarge, SearchStopped

    options = options or {}
    results = []
    for a in algorithms:
        try:
            results.append(plan(problem, a, **options.get(a, {})))
        except FrontTooLarge as exc:
            results.append(PlanResult(a, False, 0, 0.0, (), {"error": str(exc)}))
        except SearchStopped as exc:
            results.append(PlanResult(a, False, exc.expansions, exc.elapsed_s, (),
                                      {"error": str(exc), "stopped": exc.reason}))
    return results
