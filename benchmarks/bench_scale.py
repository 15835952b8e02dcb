"""How the searches scale with the map: time, expansions and peak memory per size, growth exponents.

Maps: the ``mars`` generator (:func:`planner.scenarios.mars`, the same terrain recipe, 30 % rocks,
slope limit, solar criterion) at 100^2, 250^2, 500^2 and 1000^2 cells (2000^2 with ``--big``: the
generator's crater step alone takes minutes there). Algorithms: ``astar``, ``astar-norm``,
``astar-po`` and ``pareto`` on (length, climb) through :func:`planner.plan.plan`.

Per size and algorithm it prints the search time (``time_s``: search only, JIT excluded), the
expansions, the time per expansion and the peak memory the call added: the larger of the
tracemalloc peak (NumPy arrays) and the rise of the resident-set high-water mark (VmHWM, reset
through ``/proc/self/clear_refs``; allocations inside numba kernels), with glibc's mmap threshold
pinned at 128 KiB so that freed arrays leave the resident set (``nan`` where neither is available).
Then, per algorithm, the growth exponents ``b`` of ``time ~ cells^b`` and ``expansions ~ cells^b``
(least squares on log-log), and a figure of time against cells (``--out``, default
``logs/bench_scale.png``).

Goals, printed as ratios in the same run (the machine is shared: ratios against a peer measured
in the same run, never absolute times):

* on the 1000x1000 map of the issue (``rng.random((1000, 1000)) < .2`` with
  ``np.random.default_rng(1)``, corners free, elevation ``2 sin(x/37) + 1.5 cos(y/53)``, 1 m cells,
  corner rule on): ``astar-norm`` and ``astar-po`` finish, and their time per expansion is at most
  3x that of ``astar`` on the same map, ``astar`` timed once after every second of theirs
  (:func:`interleaved`: the machine's speed drifts over a long search; the ratio against a single
  ``astar`` run is printed too);
* growth of total time with cells no worse than growth of expansions (exponent difference at most
  0.1, the noise of a shared machine);
* ``astar-po`` / ``astar-norm`` at most 1.2 on ``mars`` at sun azimuth 70 and 250 deg (the median
  of ``--pairs`` back-to-back pairs of ``plan`` calls, as ``benchmarks/bench_astar_po.py`` reads it).

Also on the goal map: the time per expansion of ``astar-norm`` / ``astar-po`` over their first
``--goal-expansions`` expansions (open list still small), against ``astar``'s.

Run: ``python -m benchmarks.bench_scale [--big] [--sizes 100 250] [--out logs/scale.png] [--no-goals |
--goals-only] [--goal-algorithms astar-norm] [--time-limit S]``.
"""

from __future__ import annotations

import argparse
import functools
import math
import statistics
import time
from pathlib import Path

import numpy as np

from benchmarks.common import paired_ratios
from planner.astar_po import MODE_NORM, MODE_PO, FlatSearch, kernel_inputs
from planner.errors import FrontTooLarge, SearchStopped
from planner.plan import plan, prepare
from planner.scenarios import from_arrays, load_scenario, mars

ALGORITHMS = ("astar", "astar-norm", "astar-po", "pareto")
OPTIONS = {"pareto": {"objectives": ("length", "climb")}}


def _status_kib(key: str) -> int | None:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def _reset_peak() -> bool:
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def goal_map(n: int = 1000):  # noqa: ANN201
    """The issue's map: 20 % random rocks (seed 1), free corners, smooth elevation, 1 m cells."""
    rng = np.random.default_rng(1)
    o = rng.random((n, n)) < 0.2
    o[0, 0] = o[-1, -1] = False
    yy, xx = np.mgrid[0:n, 0:n].astype(float)
    return from_arrays("goal", o, 2 * np.sin(xx / 37) + 1.5 * np.cos(yy / 53), 1.0, slope_limit=False)


@functools.cache
def _goal_inputs() -> tuple:
    return kernel_inputs(prepare(goal_map(1000), corner_cutting=False))


def goal_search(rule: str, **options: int) -> FlatSearch:
    """A fresh search of ``astar-norm`` or ``astar-po`` on the 1000x1000 goal map with the flat
    kernel (:class:`planner.po_flat.FlatSearch`, ``options`` its index options), as the planner
    runs it; the map is prepared once per process."""
    return FlatSearch(*_goal_inputs(), MODE_PO if rule == "astar-po" else MODE_NORM, **options)


def _pin_mmap_threshold() -> None:
    """Large allocations through mmap, so that a freed array leaves the resident set (glibc)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").mallopt(-3, 128 * 1024)  # M_MMAP_THRESHOLD
    except (OSError, AttributeError):
        pass


def measure(problem, algorithm: str, time_limit_s: float | None) -> dict:  # noqa: ANN001
    """One search: time, expansions, peak added memory (MiB), outcome."""
    import tracemalloc

    opts = dict(OPTIONS.get(algorithm, {}))
    if algorithm != "pareto" and time_limit_s:
        opts["time_limit_s"] = time_limit_s
    peak_ok = _reset_peak()
    rss0 = _status_kib("VmRSS")
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        res = plan(problem, algorithm, **opts)
        out = {"time_s": res.time_s, "expansions": res.expansions, "outcome": "found" if res.found else "no path",
               "paths": len(res.paths)}
    except SearchStopped as exc:
        out = {"time_s": exc.elapsed_s, "expansions": exc.expansions, "outcome": "stopped", "paths": 0}
    except FrontTooLarge as exc:
        out = {"time_s": time.perf_counter() - t0, "expansions": 0, "outcome": f"front too large: {exc}",
               "paths": 0}
    traced = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    hwm = _status_kib("VmHWM")
    rss = (hwm - rss0) / 1024 if (peak_ok and hwm is not None and rss0 is not None) else 0.0
    out["peak_mib"] = max(traced, rss)
    return out


def exponent(cells: list[int], values: list[float]) -> float:
    """Least-squares slope of log(value) against log(cells)."""
    x = np.log(np.asarray(cells, float))
    y = np.log(np.maximum(np.asarray(values, float), 1e-12))
    return float(np.polyfit(x, y, 1)[0]) if len(x) >= 2 else math.nan


def main() -> None:
    """Run the benchmark, print the table, the exponents and the goals, save the figure."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 250, 500, 1000])
    ap.add_argument("--big", action="store_true", help="add 2000x2000 (slow map generation)")
    ap.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS), choices=ALGORITHMS)
    ap.add_argument("--time-limit", type=float, default=600.0, help="per single-path search, seconds")
    ap.add_argument("--out", type=Path, default=Path("logs/bench_scale.png"))
    ap.add_argument("--no-goals", action="store_true", help="skip the goal runs")
    ap.add_argument("--goals-only", action="store_true", help="only the goal runs (no size table or figure)")
    ap.add_argument("--goal-algorithms", nargs="+", default=["astar-norm", "astar-po"],
                    choices=["astar-norm", "astar-po"], help="the paper's rules timed on the goal map")
    ap.add_argument("--goal-expansions", type=int, default=100_000,
                    help="also time the first N expansions of astar-norm / astar-po on the goal map")
    ap.add_argument("--pairs", type=int, default=100, help="back-to-back pairs for the mars po/norm ratio (median)")
    args = ap.parse_args()
    sizes = [] if args.goals_only else sorted(set(args.sizes + ([2000] if args.big else [])))
    _pin_mmap_threshold()

    warm = prepare(load_scenario("mars"))
    for a in args.algorithms:  # JIT compilation (or cache loading) before anything is timed
        plan(warm, a, **OPTIONS.get(a, {}))

    rows: dict[str, list[tuple[int, dict]]] = {a: [] for a in args.algorithms}
    print(f"{'cells':>9} {'algorithm':>11} {'time s':>9} {'expansions':>11} {'ns/exp':>8} {'peak MiB':>9}  outcome")
    for n in sizes:
        t0 = time.perf_counter()
        problem = prepare(mars(shape=(n, n)))
        print(f"# mars {n}x{n}: map and tables in {time.perf_counter() - t0:.1f} s", flush=True)
        for a in args.algorithms:
            r = measure(problem, a, args.time_limit)
            rows[a].append((n * n, r))
            per = r["time_s"] / r["expansions"] * 1e9 if r["expansions"] else math.nan
            print(f"{n * n:>9} {a:>11} {r['time_s']:>9.3f} {r['expansions']:>11} {per:>8.0f} "
                  f"{r['peak_mib']:>9.1f}  {r['outcome']}", flush=True)
        del problem

    growth_ok: dict[str, bool] = {}
    if sizes:
        print("\ngrowth exponents b (value ~ cells^b), fitted over", ", ".join(f"{n}^2" for n in sizes))
    for a, rs in rows.items() if sizes else ():
        done = [(c, r) for c, r in rs if r["outcome"] == "found"]
        if len(done) < 2:
            print(f"  {a:>11}: too few finished runs")
            continue
        bt = exponent([c for c, _ in done], [r["time_s"] for _, r in done])
        be = exponent([c for c, _ in done], [r["expansions"] for _, r in done])
        bm = exponent([c for c, _ in done], [max(r["peak_mib"], 1e-3) for _, r in done])
        growth_ok[a] = bt <= be + 0.1
        print(f"  {a:>11}: time {bt:5.2f}   expansions {be:5.2f}   time per expansion {bt - be:+5.2f}   "
              f"peak memory {bm:5.2f}")

    if sizes:
        _figure(rows, args.out)
    if args.no_goals:
        return
    print("\ngoals")
    gp = prepare(goal_map(1000), corner_cutting=False)
    astar = measure(gp, "astar", args.time_limit)
    base = astar["time_s"] / astar["expansions"]
    print(f"  1000x1000 goal map      astar: {astar['outcome']}, {astar['expansions']} expansions, "
          f"{astar['time_s']:.3f} s, {base * 1e9:.0f} ns/expansion")
    for a in args.goal_algorithms:
        r = interleaved(gp, MODE_NORM if a == "astar-norm" else MODE_PO, args.time_limit)
        per = r["time_s"] / r["expansions"]
        ratio = per / r["astar_s_per_expansion"]
        print(f"  1000x1000 goal map {a:>10}: {r['outcome']}, {r['expansions']} expansions, {r['time_s']:.2f} s, "
              f"{per * 1e9:.0f} ns/expansion; astar in the same stretches ({r['astar_runs']} runs) "
              f"{r['astar_s_per_expansion'] * 1e9:.0f} ns/expansion: {ratio:.2f}x  -> "
              f"{'met' if r['outcome'] == 'found' and ratio <= 3 else 'NOT met'} (finish, <= 3x); "
              f"against the single astar run above {per / base:.2f}x")
    for a, mode in (("astar-norm", MODE_NORM), ("astar-po", MODE_PO)):
        if a not in args.goal_algorithms:
            continue
        per = first_expansions(gp, mode, args.goal_expansions)
        print(f"  1000x1000 goal map {a:>10}: first {args.goal_expansions} expansions {per * 1e9:.0f} ns/expansion, "
              f"{per / base:.2f}x astar's")
    for a, ok in growth_ok.items():
        print(f"  growth of time no worse than growth of expansions, {a:>11}: {'met' if ok else 'NOT met'}")
    for az in (70.0, 250.0):  # the median of back-to-back pairs, as benchmarks/bench_astar_po.py reads it
        problem = prepare(load_scenario("mars", sun_azimuth_deg=az))
        plan(problem, "astar-norm")
        plan(problem, "astar-po")
        ratio = statistics.median(paired_ratios(lambda p=problem: plan(p, "astar-norm").time_s,
                                                lambda p=problem: plan(p, "astar-po").time_s, args.pairs))
        print(f"  mars az {az:5.1f}: astar-po / astar-norm = {ratio:.3f} (median of {args.pairs} pairs)  -> "
              f"{'met' if ratio <= 1.2 else 'NOT met'} (<= 1.2)")


def interleaved(problem, mode: int, time_limit_s: float | None, slice_s: float = 1.0) -> dict:  # noqa: ANN001
    """The paper's rule ``mode`` on the planner's kernel (as :func:`planner.plan.plan` runs it), in
    slices of about ``slice_s`` seconds with one ``astar`` search on the same map after each: the
    two are timed in the same stretches of the machine's time.

    On this shared machine the speed of a long search drifts by 10-40 % over minutes (neighbours'
    cache and memory traffic), more than the effects measured, and the rule's search takes minutes
    where ``astar``'s takes milliseconds: a ratio against one ``astar`` run measures the drift too.
    Returns the rule's search time (``time_s``), expansions and outcome (``found``, ``no path`` or
    ``stopped`` at ``time_limit_s``) and ``astar``'s seconds per expansion over its ``astar_runs``
    runs.
    """
    args = (*kernel_inputs(problem), mode)
    FlatSearch(*args).advance(1000)  # compiled (or loaded) outside the clock
    plan(problem, "astar")
    t_rule = t_astar = 0.0
    e_astar = runs = 0
    budget = 1000
    t0 = time.perf_counter()
    run = FlatSearch(*args)
    t_rule += time.perf_counter() - t0
    done = False
    while not done and not (time_limit_s and t_rule >= time_limit_s and runs):
        before = run.expansions
        t0 = time.perf_counter()
        done, after = run.advance(budget)
        dt = time.perf_counter() - t0
        t_rule += dt
        a = plan(problem, "astar")
        t_astar += a.time_s
        e_astar += a.expansions
        runs += 1
        if dt > 0 and after > before:  # next slice: about slice_s seconds
            budget = max(1000, int((after - before) * slice_s / dt))
    outcome = ("found" if len(run.path()) else "no path") if done else "stopped"
    return {"time_s": t_rule, "expansions": run.expansions, "outcome": outcome,
            "astar_s_per_expansion": t_astar / max(e_astar, 1), "astar_runs": runs}


def first_expansions(problem, mode: int, n: int) -> float:  # noqa: ANN001
    """Seconds per expansion of the planner's kernel for the paper's rule ``mode`` over the first ``n``
    expansions (the open list is still small then; it grows with the search)."""
    args = (*kernel_inputs(problem), mode)
    FlatSearch(*args).advance(1000)  # compiled (or loaded) outside the clock
    run = FlatSearch(*args)
    t0 = time.perf_counter()
    run.advance(n)
    return (time.perf_counter() - t0) / max(run.expansions, 1)


def _figure(rows: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for a, rs in rows.items():
        done = [(c, r["time_s"]) for c, r in rs if r["outcome"] == "found"]
        if done:
            ax.loglog(*zip(*done, strict=True), marker="o", label=a)
    ax.set_xlabel("cells")
    ax.set_ylabel("search time (s)")
    ax.set_title("Search time against map size (mars generator)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    print(f"figure: {out}")


if __name__ == "__main__":
    main()
