"""Where a sweep's items run: this process, local worker processes, or Ray; and the resumable loop.

Local workers are started once per sweep, after this process has imported and warmed up what an
item needs (:func:`_warm_parent`: the planner modules, the numba code of every algorithm, MuJoCo
when simulating), by ``fork`` where there is one: they start warm in milliseconds instead of
re-importing everything (``spawn``: about 2.5 s each). They ignore Ctrl-C (the parent stops them),
are killed by the kernel when the parent dies, even by SIGKILL (``PR_SET_PDEATHSIG``), and there are
never more of them than items. The parent's objects are frozen out of the garbage collector while
they fork (:func:`_gc_frozen`). A worker hands back each item's record with its JSON already
encoded (:class:`Finished`: the results-file line and the ``rows.json`` entry): the encoding runs
in parallel, the parent only writes. The results file is locked (``flock``) while a
sweep uses it: a second sweep into the same ``--out`` is refused instead of computing every item
twice. Each line is flushed when its item is done; ``fsync`` runs at most every
:data:`SYNC_EVERY_S` and at the end.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from planner.errors import InputError
from planner.scenarios import paper_sim_index
from sim.experiments.sweep.spec import (
    BACKENDS,
    RAY_MISSING,
    Item,
    SweepConfig,
    SweepSpec,
    natural_key,
    pareto_available,
)
from sim.experiments.sweep.store import (
    Finished,
    Row,
    SweepOutcome,
    finish_item,
    read_results,
    results_line,
    results_path,
)
from sim.experiments.workers import ignore_sigint, signals_blocked, stop_pool, warm_up

# ------------------------------------------------------------------------------------- backends


def _schedule_key(item: Item) -> tuple[Any, ...]:
    """Order of computation: big grids first (keeps the workers busy to the end), then ``paper-sim``
    layout by layout (``paper-sim:0, 10, ..., 70, 1, 11, ...``) so that a partial run covers every
    terrain; the rows are sorted by id afterwards whatever this order."""
    k = paper_sim_index(item.scenario) or 0
    return (item.scenario != "mars", k % 10, k // 10, natural_key(item.id))


#: Seconds between two ``fsync`` of the results file (every line is flushed as soon as its item is done).
SYNC_EVERY_S = 1.0


def _work(item: Item, config: SweepConfig) -> Finished:
    return finish_item(item, config)


def _warm_parent(items: list[Item], config: SweepConfig) -> None:
    """Import and warm up, in this process, what :func:`run_item` needs, so that forked workers
    inherit it: every algorithm runs once on a tiny crop of the first item's problem."""
    import sim.experiments.pipeline  # noqa: F401 - imported for the forked workers
    from planner.plan import prepare, resolve

    scenario = items[0].load()
    problem = prepare(scenario, config.corner_cutting)
    pareto = {"objectives": config.pareto_objectives(scenario.solar_criterion), "epsilon": config.epsilon}
    for a in config.algorithms:
        if a == "pareto" and not pareto_available():
            continue
        resolve(a)
        warm_up(problem, a, pareto if a == "pareto" else {})
    if config.simulate:
        import sim.physics.episode  # noqa: F401


def _worker_init(close_fds: tuple[int, ...]) -> None:
    """A forked worker: :func:`ignore_sigint`, and close the results file it inherited (its ``flock``
    belongs to the parent: a worker still alive must not keep it)."""
    ignore_sigint()
    for fd in close_fds:
        with contextlib.suppress(OSError):
            os.close(fd)


def _run_local(items: list[Item], config: SweepConfig, workers: int,
               close_fds: tuple[int, ...] = ()) -> Iterator[Finished]:
    workers = min(workers, len(items))
    if workers <= 1:
        for it in items:
            yield _work(it, config)
        return
    fork = "fork" in multiprocessing.get_all_start_methods()
    if fork:
        _warm_parent(items, config)
    ex = None
    try:  # a Ctrl-C held back while the workers start surfaces as the mask is restored: inside this try
        with signals_blocked():  # workers start with SIGINT and SIGTERM blocked: no traceback at start-up
            ex = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context(
                "fork" if fork else "spawn"), initializer=_worker_init, initargs=(close_fds if fork else (),))
            with _gc_frozen(fork):  # the workers are forked at the first submit
                pending = {ex.submit(_work, it, config) for it in items}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=lambda f: natural_key(f.result().record["id"])):
                yield fut.result()
    except BaseException:
        if ex is not None:
            stop_pool(ex)  # cancels what is queued and stops items still running
        raise
    ex.shutdown(wait=True)


@contextlib.contextmanager
def _gc_frozen(frozen: bool) -> Iterator[None]:
    """Fork inside this: the parent's objects are moved out of the garbage collector's reach
    (:func:`gc.freeze`), so that a collection in a forked worker does not touch, and thereby copy,
    every memory page it shares with the parent; the parent takes them back afterwards."""
    import gc

    if frozen:
        gc.freeze()
    try:
        yield
    finally:
        if frozen:
            gc.unfreeze()


def _require_ray() -> Any:
    """The ``ray`` module, or the one-line ``InputError`` :data:`RAY_MISSING`."""
    try:
        import ray
    except ImportError:
        raise InputError(RAY_MISSING) from None
    return ray


def _run_ray(items: list[Item], config: SweepConfig, workers: int, address: str | None) -> Iterator[Finished]:
    ray = _require_ray()
    started = False
    if not ray.is_initialized():
        try:
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=min(workers, len(items)), include_dashboard=False, log_to_driver=False)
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
    from sim.recording.runfiles import ensure_log_dir, write_error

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
    try:
        fh = path.open("a+", encoding="utf-8")
    except OSError as exc:
        raise write_error(path, exc) from None
    with fh:
        _lock(fh, path)
        return _sweep(spec, path, fh, workers, backend, address, progress, time_limit_s)


def _lock(fh: Any, path: Path) -> None:
    """Hold an exclusive ``flock`` on the results file (released when it is closed)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        return
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise InputError(f"another sweep is writing {path}: wait for it to finish, or give another --out") from None
    except OSError:  # a file system without locks
        return


def _sweep(spec: SweepSpec, path: Path, fh: Any, workers: int, backend: str, address: str | None,
           progress: Callable[[int, int, str | None], None] | None, time_limit_s: float | None) -> SweepOutcome:
    from sim.recording.runfiles import write_error

    fp = spec.config.fingerprint()
    wanted = {it.id for it in spec.items}
    loaded, damaged = read_results(path, spec.config)
    done = {k: v for k, v in loaded.items() if k in wanted}
    reused = len(done)
    todo = sorted((it for it in spec.items if it.id not in done), key=_schedule_key)
    total = len(spec.items)
    notes = [] if "pareto" not in spec.config.algorithms or pareto_available() else \
        ["pareto skipped: planner.mosearch is not installed"]
    if damaged:
        notes.append(f"skipped {damaged} damaged line(s) of {path}; items without a valid record are computed again")
    if progress:
        progress(len(done), total, None)
    t_start = time.monotonic()
    computed = 0
    item_json: dict[str, str] = {}
    if todo:
        runner = (_run_local(todo, spec.config, int(workers), (fh.fileno(),)) if backend == "local"
                  else _run_ray(todo, spec.config, int(workers), address))
        try:
            fh.seek(0, os.SEEK_END)
            if fh.tell() > 0:
                with path.open("rb") as last:
                    last.seek(-1, os.SEEK_END)
                    if last.read(1) != b"\n":  # a killed run left half a line
                        fh.write("\n")
            synced = time.monotonic()
            for fin in runner:
                rec = fin.record
                fh.write(results_line(fp, fin.encoded) + "\n")
                fh.flush()  # a killed run keeps every finished item
                if time.monotonic() - synced >= SYNC_EVERY_S:  # and a crashed machine most of them
                    os.fsync(fh.fileno())
                    synced = time.monotonic()
                done[rec["id"]] = rec
                item_json[rec["id"]] = fin.item_json
                computed += 1
                if progress:
                    progress(len(done), total, rec["id"])
                if time_limit_s is not None and time.monotonic() - t_start > time_limit_s:
                    break
            os.fsync(fh.fileno())
        except OSError as exc:
            raise write_error(path, exc) from None
        except BaseException:  # Ctrl-C: the lines are flushed; sync them too if the disk lets us
            with contextlib.suppress(OSError):
                os.fsync(fh.fileno())
            raise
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
    return SweepOutcome(rows, records, computed, reused, path, tuple(notes), item_json)
