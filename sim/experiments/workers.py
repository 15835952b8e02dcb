"""Worker processes: the one start-up rule (Ctrl-C is the parent's) and the episode pool of a run."""

from __future__ import annotations

import multiprocessing
import signal
from typing import Any


def ignore_sigint() -> None:
    """Worker initializer: Ctrl-C goes to the parent, which stops the workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _episode_job(job: tuple[Any, ...]) -> Any:
    """Run one episode in a worker process."""
    from sim.physics.episode import run_episode

    scenario, cells, algorithm, k, config, model, truth, navigation = job
    return run_episode(scenario, cells, algorithm, k, config, model_path=model, truth=truth, navigation=navigation)


class EpisodePool:
    """Episodes keyed by their cell path: computed on demand (``jobs <= 1``) or in worker processes.

    Parameters
    ----------
    jobs
        Worker processes (``spawn``); 1 or less computes each episode in this process when asked.
    """

    def __init__(self, jobs: int) -> None:
        self._jobs: dict[Any, tuple[Any, ...]] = {}
        self._async: dict[Any, Any] = {}
        self._pool = (multiprocessing.get_context("spawn").Pool(jobs, initializer=ignore_sigint)
                      if jobs > 1 else None)

    def submit(self, key: Any, job: tuple[Any, ...]) -> None:
        """Queue the episode ``job`` (scenario, cells, algorithm, path index, config, model, ground truth,
        navigation) under ``key``;
        a repeated key is simulated once."""
        if key in self._jobs:
            return
        self._jobs[key] = job
        if self._pool is not None:
            self._async[key] = self._pool.apply_async(_episode_job, (job,))

    def result(self, key: Any) -> Any:
        """The episode's trace (waits for its worker, or runs it here)."""
        if self._pool is not None:
            return self._async[key].get()
        from sim.physics import episode  # looked up at call time (tests replace run_episode)

        scenario, cells, algorithm, k, config, model, truth, navigation = self._jobs[key]
        return episode.run_episode(scenario, cells, algorithm, k, config, model_path=model, truth=truth,
                                   navigation=navigation)

    def close(self, terminate: bool = False) -> None:
        """Stop the workers (``terminate``: without waiting for running episodes)."""
        if self._pool is None:
            return
        if terminate:
            self._pool.terminate()
        else:
            self._pool.close()
        self._pool.join()
        self._pool = None
