"""Expansions and paths of every single-path search are unchanged against fixtures recorded from
the kernels before the sub-linear selection (commit 901961e): same expansions, same path. The
``astar`` entries were re-recorded when its heap moved to integer keys (ties on ``f`` and ``g``
now go to the larger cell index; 9 of 108 cases expand or return a different shortest path).

``tests/data/search_fixtures.json`` maps a case to ``{algorithm: [expansions, path hash]}``; the
hash is the first 16 hex digits of the SHA-256 of the path's ``(N, 2)`` int64 cells.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from helpers import random_scenario

from planner.plan import plan, prepare
from planner.scenarios import load_scenario

FIXTURES = json.loads((Path(__file__).parent / "data" / "search_fixtures.json").read_text())


def _problem(case: str):  # noqa: ANN202
    kind, *rest = case.split(":")
    if kind == "paper-sim":
        return prepare(load_scenario(case))
    if kind == "random":
        seed = int(rest[0])
        return prepare(random_scenario(25 + seed, 30, seed, 0.25), corner_cutting=rest[1] == "cc1")
    az = float(rest[0][2:])
    return prepare(load_scenario("mars", sun_azimuth_deg=az), corner_cutting=rest[1] == "cc1")


def path_hash(cells: np.ndarray) -> str:
    """Hash of a path's cells as recorded in the fixtures."""
    cells = np.ascontiguousarray(np.asarray(cells, dtype=np.int64).reshape(-1, 2))
    return hashlib.sha256(cells.tobytes()).hexdigest()[:16]


def test_fixtures_cover_the_scenarios() -> None:
    assert sum(k.startswith("paper-sim:") for k in FIXTURES) == 80
    assert {k for k in FIXTURES if k.startswith("mars")} == {
        f"mars:az{az}:cc{c}" for az in (70, 250) for c in (0, 1)}


@pytest.mark.parametrize("case", sorted(FIXTURES))
def test_search_unchanged(case: str) -> None:
    problem = _problem(case)
    for algorithm, (expansions, digest) in FIXTURES[case].items():
        res = plan(problem, algorithm)
        assert res.expansions == expansions, algorithm
        assert path_hash(res.paths[0].cells if res.found else np.zeros((0, 2))) == digest, algorithm
