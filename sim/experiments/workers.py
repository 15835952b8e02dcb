"""Worker processes: the start-up rules (Ctrl-C is the parent's, a worker dies with its parent), the
episode pool of a run, and searches guarded in a child process (Ctrl-C and a time limit).

Why a child process for a search
--------------------------------
The search kernels are numba ``nopython`` code that holds the GIL and never returns to the
interpreter until it is done, so a Python signal handler (Ctrl-C, SIGTERM) cannot run and a
watchdog thread cannot run either. :func:`guarded_plan_all` therefore runs each algorithm's
search in a child made with ``fork`` (the prepared problem, the imported modules and the loaded
numba code are inherited; nothing is pickled on the way in) while the parent waits on a pipe in
slices of :data:`POLL_S` seconds. The parent stays responsive:

* Ctrl-C / SIGTERM in the parent: the child is killed (SIGKILL), and :class:`SearchInterrupted`
  (a ``KeyboardInterrupt``) carries the results of the algorithms that had finished;
* ``time_limit_s``: the search becomes a result without paths whose ``extra["error"]`` says so (as a
  search stopped at its memory bound does in :func:`planner.plan.plan_all`): the command line
  prints it in one line and exits 2. A search that takes ``time_limit_s`` (:func:`stops_itself`:
  ``astar``, ``astar-norm``, ``astar-po``) is given it, stops itself and says after how many
  expansions; the others, and one that has not answered :data:`SELF_STOP_GRACE_S` later, are
  killed at the limit.

The child ignores SIGINT and SIGTERM (a terminal's Ctrl-C, or a SIGTERM to the process group, reaches
it too; the parent decides, keeping a search that has just finished), and is killed by the kernel
if the parent dies
(``PR_SET_PDEATHSIG``). SIGINT is blocked in the parent around ``fork`` so that it cannot reach
the child before it ignores it (no traceback, ever). The cost is one ``fork`` per search (a few
milliseconds); on platforms without ``fork`` the searches run in this process, unguarded.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import dataclasses
import multiprocessing
import os
import pickle
import select
import signal
import sys
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

#: Seconds between two looks at a running search (Ctrl-C is answered within this time).
POLL_S = 0.05

_PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """Ask Linux to kill this process when its parent dies (``prctl(PR_SET_PDEATHSIG, SIGKILL)``);
    exit at once if the parent is already gone. A no-op elsewhere."""
    if not sys.platform.startswith("linux"):
        return
    parent = os.getppid()
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent or parent == 1:  # the parent died before prctl took effect
        os._exit(1)


def ignore_sigint() -> None:
    """Worker initializer: Ctrl-C goes to the parent, which stops the workers; SIGTERM (how the
    parent stops them) has its default action, whatever handler a forked worker inherited; the
    worker dies with its parent (even a SIGKILLed one)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    die_with_parent()
    if hasattr(signal, "pthread_sigmask"):  # blocked by the parent around the fork (signals_blocked)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


@contextlib.contextmanager
def signals_blocked(ignore: bool = False) -> Iterator[None]:
    """Start worker processes inside this, so that a Ctrl-C during their start-up cannot print a
    ``KeyboardInterrupt`` traceback from them.

    SIGINT and SIGTERM are blocked in this thread: a child made by ``fork`` inherits the mask and
    ignores SIGINT, and gives SIGTERM its default action, before it unblocks them
    (:func:`ignore_sigint`). Without SIGTERM in the mask, a parent that stops a worker just forked
    (a Ctrl-C as its pool starts) could reach it while it still has the parent's SIGTERM handler,
    which raises ``KeyboardInterrupt``: a traceback from the worker. ``ignore`` (for ``spawn``,
    whose interpreter imports for seconds and whose mask ``subprocess`` resets) also sets SIGINT to
    be ignored, a disposition that survives ``exec`` (in the main thread only): a Ctrl-C within
    those few milliseconds is then lost when another thread (a BLAS pool) takes it. Otherwise a
    Ctrl-C meanwhile arrives at the end (where the caller's ``try`` must already hold the pool, to
    stop it: :func:`stop_pool`).
    """
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    in_main = ignore and threading.current_thread() is threading.main_thread()
    handler = signal.signal(signal.SIGINT, signal.SIG_IGN) if in_main else None
    try:
        yield
    finally:
        if in_main:
            signal.signal(signal.SIGINT, handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def stop_pool(ex: Any) -> None:
    """Stop a ``ProcessPoolExecutor`` at once (on Ctrl-C or an error): its processes are terminated
    (they ignore SIGINT) and reaped, what is queued is cancelled, and its manager thread, which
    finds the pool broken, is waited for (milliseconds).

    Not waiting for that thread (``shutdown(wait=False)``) leaves it closing its wake-up pipe while
    Python 3.11's exit hook writes to it (``concurrent.futures.process._python_exit`` checks that the
    pipe is open without the lock): an ignored ``OSError: Bad file descriptor`` and its traceback on
    stderr after the command's line (once in the fresh-clone suite at ``cada287``)."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    for proc in procs:
        proc.terminate()
    for proc in procs:
        proc.join(timeout=2)
    ex.shutdown(wait=True, cancel_futures=True)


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
        Worker processes, forked from this process (warm: MuJoCo and the model code are already
        imported; ``spawn`` where there is no ``fork``); 1 or less computes each episode in this
        process when asked. They start with SIGINT blocked and ignore it (Ctrl-C is the parent's),
        and die with the parent.
    """

    def __init__(self, jobs: int) -> None:
        self._jobs: dict[Any, tuple[Any, ...]] = {}
        self._async: dict[Any, Any] = {}
        self._pool = None
        if jobs > 1:
            fork = "fork" in multiprocessing.get_all_start_methods()
            try:  # a Ctrl-C held back while forking surfaces as the mask is restored: the pool stops
                with signals_blocked(ignore=not fork):
                    self._pool = multiprocessing.get_context("fork" if fork else "spawn").Pool(
                        jobs, initializer=ignore_sigint)
            except BaseException:
                self.close(terminate=True)
                raise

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
        pool, self._pool = self._pool, None
        if terminate:
            pool.terminate()
        else:
            pool.close()
        pool.join()


# ------------------------------------------------------------------------------ guarded searches


class SearchInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM) during :func:`guarded_plan_all`; ``results`` are the finished searches."""

    def __init__(self, results: list[Any]) -> None:
        super().__init__()
        self.results = results


def time_limit_message(limit_s: float, expansions: int | None = None) -> str:
    """``extra["error"]`` of a search stopped at its time limit (after ``expansions``, when known)."""
    after = "" if expansions is None else f" after {expansions:,} expansions"
    return f"stopped at the time limit of {limit_s:g} s (--time-limit){after}; no path"


#: Seconds the parent waits past the time limit for a search that stops itself there (it checks
#: the limit between slices of about 0.05 s: :func:`planner.astar.run_in_slices`) before it kills it.
SELF_STOP_GRACE_S = 1.0


def stops_itself(algorithm: str) -> bool:
    """Whether the search of ``algorithm`` takes ``time_limit_s`` (and so reports, when stopped,
    how far it got); the others are killed at the limit."""
    import inspect

    from planner.plan import resolve

    return "time_limit_s" in inspect.signature(resolve(algorithm)).parameters


def check_time_limit(limit_s: float | None) -> float | None:
    """``--time-limit`` validated (a positive finite number of seconds, or ``None``)."""
    import math

    from planner.errors import InputError

    if limit_s is not None and not (math.isfinite(limit_s) and limit_s > 0):
        raise InputError(f"--time-limit must be a positive number of seconds, got {limit_s:g}")
    return limit_s


def _child(problem: Any, algorithm: str, options: dict[str, Any], wfd: int) -> None:
    """The forked child: one search, its pickled outcome written to ``wfd``; never returns."""
    status = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        die_with_parent()
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
        from planner.plan import plan_all

        try:
            payload: tuple[str, Any] = ("ok", plan_all(problem, [algorithm], {algorithm: options})[0])
        except BaseException as exc:  # noqa: BLE001 - handed to the parent, which raises it
            payload = ("raise", exc)
        try:
            data = pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:  # noqa: BLE001 - an unpicklable exception: its text
            data = pickle.dumps(("raise", RuntimeError(f"{type(payload[1]).__name__}: {payload[1]}")))
        view = memoryview(data)
        while view:
            view = view[os.write(wfd, view):]
    except BaseException:  # noqa: BLE001 - the parent reports a child that wrote nothing
        status = 1
    finally:
        os._exit(status)


def _kill(pid: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)
    with contextlib.suppress(ChildProcessError):
        os.waitpid(pid, 0)


def _drain(rfd: int, chunks: list[bytes]) -> Any:
    """The child's result if it has already written all of it (no waiting), else ``None``."""
    try:
        while select.select([rfd], [], [], 0)[0]:
            chunk = os.read(rfd, 1 << 20)
            if not chunk:
                kind, value = pickle.loads(b"".join(chunks))
                return value if kind == "ok" else None
            chunks.append(chunk)
    except Exception:  # noqa: BLE001 - half a result is no result
        return None
    return None


def _search_in_child(problem: Any, algorithm: str, options: dict[str, Any], limit_s: float | None) -> Any:
    """One search in a forked child; its :class:`PlanResult`, or ``None`` at the time limit."""
    rfd, wfd = os.pipe()
    pid = 0
    try:  # a Ctrl-C held back while forking surfaces as the mask is restored: the child is stopped
        with signals_blocked():
            pid = os.fork()
            if pid == 0:  # pragma: no cover - the child
                os.close(rfd)
                _child(problem, algorithm, options, wfd)
    except BaseException:
        if pid > 0:
            _kill(pid)
        os.close(rfd)
        raise
    finally:
        os.close(wfd)
    chunks: list[bytes] = []
    t0 = time.monotonic()
    try:
        while True:
            wait = POLL_S if limit_s is None else max(0.0, min(POLL_S, t0 + limit_s - time.monotonic()))
            ready, _, _ = select.select([rfd], [], [], wait)
            if ready:
                chunk = os.read(rfd, 1 << 20)
                if not chunk:
                    break
                chunks.append(chunk)
            elif limit_s is not None and time.monotonic() - t0 >= limit_s:
                _kill(pid)
                return None
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt):  # a search that has just finished is kept
            exc.result = _drain(rfd, chunks)  # type: ignore[attr-defined]
        _kill(pid)
        raise
    finally:
        os.close(rfd)
    _, status = os.waitpid(pid, 0)
    if not chunks:
        code = os.waitstatus_to_exitcode(status)
        raise RuntimeError(f"the {algorithm} search process ended without a result (exit status {code})")
    kind, value = pickle.loads(b"".join(chunks))
    if kind == "raise":
        raise value
    return value


_warm: set[tuple[str, str]] = set()


def warm_up(problem: Any, algorithm: str, options: dict[str, Any]) -> None:
    """Run ``algorithm`` once in this process on a free 6 x 6 crop of ``problem`` (same array types,
    same options), so that its compiled code is loaded before a child is forked. Best effort: a
    failure here only means the child loads the code itself."""
    import dataclasses

    from planner.costmap import Costmap
    from planner.plan import plan_all, prepare

    key = (algorithm, repr(sorted(options.items())))
    if key in _warm:
        return
    _warm.add(key)
    sc = problem.scenario
    cm = sc.costmap
    k = min(6, *cm.obstacle.shape)
    try:
        small = Costmap(cm.cell_size_m, np.zeros_like(cm.obstacle[:k, :k]),
                        np.ascontiguousarray(cm.elevation_m[:k, :k]), cm.max_slope_deg)
        tiny = dataclasses.replace(sc, costmap=small, start=(0, 0), goal=(k - 1, k - 1))
        plan_all(prepare(tiny, problem.corner_cutting), [algorithm], {algorithm: options})
    except Exception:  # noqa: BLE001, S110 - best effort (the real search reports real problems)
        pass


def guarded_plan_all(problem: Any, algorithms: list[str], options: dict[str, dict[str, Any]] | None = None,
                     time_limit_s: float | None = None) -> list[Any]:
    """:func:`planner.plan.plan_all`, each search in a child process; see the module docstring.

    Parameters
    ----------
    problem
        The prepared :class:`planner.plan.SearchProblem`.
    algorithms
        Command-line names, in order.
    options
        Search options per algorithm.
    time_limit_s
        Wall-clock seconds per search (``None``: no limit).

    Raises
    ------
    SearchInterrupted
        On Ctrl-C or SIGTERM (as ``KeyboardInterrupt``), with the finished results.
    planner.errors.InputError
        Whatever a search raises is raised here.
    """
    from planner.plan import PlanResult, plan_all

    options = options or {}
    check_time_limit(time_limit_s)
    if not hasattr(os, "fork"):
        return plan_all(problem, algorithms, options)
    results: list[Any] = []
    for a in algorithms:
        t0 = time.monotonic()
        opts = dict(options.get(a, {}))
        deadline = time_limit_s
        if time_limit_s is not None and stops_itself(a):  # it stops at the limit, saying how far it got;
            opts["time_limit_s"] = time_limit_s  # the parent's kill is the backstop
            deadline = time_limit_s + SELF_STOP_GRACE_S
        try:
            warm_up(problem, a, dict(options.get(a, {})))
            t0 = time.monotonic()
            result = _search_in_child(problem, a, opts, deadline)
        except KeyboardInterrupt as exc:
            if getattr(exc, "result", None) is not None:
                results.append(exc.result)
            raise SearchInterrupted(results) from None
        if result is None:
            result = PlanResult(a, False, 0, time.monotonic() - t0, (), {"error": time_limit_message(time_limit_s)})
        elif result.extra.get("stopped") == "time limit":
            result = dataclasses.replace(result, extra={
                **result.extra, "error": time_limit_message(time_limit_s, result.expansions)})
        results.append(result)
    return results
