"""Test helpers importable from any test module (``from helpers import random_scenario``)."""

from __future__ import annotations

import numpy as np

from planner.scenarios import Scenario, from_arrays
from planner.sun import Sun

DEFAULT_SUN = Sun(70.0, 30.0)


def random_scenario(
    rows: int, cols: int, seed: int, obstacle_fraction: float = 0.25, relief_m: float = 2.0,
    sun: Sun | None = DEFAULT_SUN,
) -> Scenario:
    """A random grid with free corners as start and goal (no slope limit)."""
    rng = np.random.default_rng(seed)
    occ = rng.random((rows, cols)) < obstacle_fraction
    occ[0, 0] = occ[-1, -1] = False
    elev = rng.random((rows, cols)) * relief_m
    return from_arrays("random", occ, elev, 1.0, sun=sun, slope_limit=False)


def random_open_list_steps(ol, rng: np.random.Generator, n: int, k: int, steps: int,  # noqa: ANN001
                           scale: np.ndarray | None = None):  # noqa: ANN201
    """Drive an open list ``ol`` (``state``, ``order_of``, ``enter(cell, crit, order)``,
    ``leave(cell)``) through ``steps`` random entries, re-entries (a cell's criteria change, as when
    its g improves; it keeps its entry order) and removals over ``n`` cells and ``k`` criteria;
    yield the open cells after each step. Half the runs use coarse values (ties and duplicates);
    ``scale`` multiplies the criteria (different magnitudes)."""
    coarse = rng.random() < 0.5
    counter = 0
    for _ in range(steps):
        if (ol.state == 1).any() and rng.random() < 0.3:
            ol.leave(int(rng.choice(np.flatnonzero(ol.state == 1))))
        else:
            cell = int(rng.integers(n))
            crit = rng.random(k)
            if coarse:
                crit = np.round(crit * 4) / 4
            counter += 1
            ol.enter(cell, crit if scale is None else crit * scale,
                     counter if ol.state[cell] != 1 else int(ol.order_of[cell]))
        yield np.flatnonzero(ol.state == 1)


def interrupt_episode_on_call(monkeypatch, n: int) -> None:  # noqa: ANN001
    """Make ``sim.physics.episode.run_episode`` raise KeyboardInterrupt on its ``n``-th call (Ctrl-C mid-run)."""
    import sim.physics.episode

    real = sim.physics.episode.run_episode
    calls: list[int] = []

    def interrupted(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        calls.append(1)
        if len(calls) == n:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(sim.physics.episode, "run_episode", interrupted)


def png_has_colour(path, rgb: tuple[float, float, float], region: tuple[float, float] = (0.0, 1.0),
                   tol: float = 0.02) -> bool:  # noqa: ANN001
    """Whether the PNG holds pixels of colour ``rgb`` (0..1) in the horizontal band ``region``
    (fractions of the width): a check that a figure really drew a given element."""
    from matplotlib import image

    img = image.imread(str(path))[..., :3]
    lo, hi = (int(f * img.shape[1]) for f in region)
    band = img[:, lo:hi]
    return bool((abs(band - np.array(rgb)).max(axis=-1) <= tol).any())
