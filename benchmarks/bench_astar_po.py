"""``astar-po`` against ``astar-norm`` on ``mars`` (the paper reports A*-PO 1.17x slower).

Search time only (tables built once, JIT warmed), best of N alternating runs, at sun azimuth 70 and
250 deg, on the planner's flat kernel (:mod:`planner.po_flat`: ``astar-po`` on the box kernel of
:mod:`planner.po_box` while its open list is short, which on ``mars`` is always), and for comparison
``astar-po`` on the front kernel from the start (``front``: ``box_until=0``, the planner's kernel
before the box kernel), the tree kernel (``kernel="tree"``), the original kernel (plain scans,
``planner.astar_po.reference_kernel``) and the flat kernel compiled *with* numba's reference
counting (what ``_nrt=False`` saves).
The headline ratio is the median of ``--pairs`` back-to-back pairs of searches
(:func:`benchmarks.common.paired_ratios`, with the quartiles), each timed as the planner times it
(``SearchOutput.time_s``: the kernel's state built and the search run); the best-of-``--repeat``
times of every kernel follow (their ratio moved by 0.3 between runs on this shared machine).
Run: ``python -m benchmarks.bench_astar_po``. Goal: ratio at most 1.2.
"""

from __future__ import annotations

import argparse
import statistics

from numba import njit

from benchmarks.common import best_of, paired_ratios
from planner.astar_po import KERNELS, MODE_NORM, MODE_PO, kernel_inputs, reference_kernel, search_norm, search_po
from planner.plan import prepare
from planner.po_flat import FlatSearch, flat_slice
from planner.scenarios import load_scenario

_counted_slice = njit(flat_slice.py_func)  # the same kernel with numba's reference counting on


class CountedFlatSearch(FlatSearch):
    """:class:`planner.po_flat.FlatSearch` on :data:`_counted_slice` (the front kernel: run with ``box_until=0``)."""

    def _slice(self, budget: int) -> int:
        return _counted_slice(*self.slice_args(), budget)


def main() -> None:
    """Run the benchmark and print the ratios."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--pairs", type=int, default=200)
    args = ap.parse_args()
    args.pairs = max(args.pairs, 2)  # (quartiles need two)
    searches = {"astar-norm": search_norm, "astar-po": search_po}
    for az in (70.0, 250.0):
        problem = prepare(load_scenario("mars", sun_azimuth_deg=az))
        ratios = paired_ratios(lambda p=problem: search_norm(p).time_s, lambda p=problem: search_po(p).time_s,
                               args.pairs)
        q1, med, q3 = statistics.quantiles(ratios, n=4)
        print(f"mars az {az:5.1f}: astar-po / astar-norm = {med:.3f} (median of {len(ratios)} pairs; quartiles "
              f"{q1:.3f}-{q3:.3f})  (goal <= 1.2)")
        t: dict[tuple[str, str], float] = {}
        for _ in range(args.repeat):  # alternate everything, keep the best of each
            for a, fn in searches.items():
                for kernel in KERNELS:
                    dt = fn(problem, kernel=kernel).time_s
                    t[a, kernel] = min(dt, t.get((a, kernel), float("inf")))
        args_k = kernel_inputs(problem)
        for name, mode in (("astar-norm", MODE_NORM), ("astar-po", MODE_PO)):
            reference_kernel(*args_k, mode, True)
            t[name, "reference"], _ = best_of(lambda mode=mode, a=args_k: reference_kernel(*a, mode, True),
                                              args.repeat)
        FlatSearch(*args_k, MODE_PO, box_until=0).run_to_end()  # astar-po on the front kernel from the start
        t["astar-po", "front"], _ = best_of(lambda a=args_k: FlatSearch(*a, MODE_PO, box_until=0).run_to_end(),
                                            args.repeat)
        t["astar-norm", "front"] = t["astar-norm", "flat"]  # (the front kernel is astar-po's only)
        for name, mode in (("astar-norm", MODE_NORM), ("astar-po", MODE_PO)):
            CountedFlatSearch(*args_k, mode, box_until=0).run_to_end()  # compiled outside the clock
            t[name, "counted"], _ = best_of(
                lambda mode=mode, a=args_k: CountedFlatSearch(*a, mode, box_until=0).run_to_end(), args.repeat)
        flat_po, flat_norm = t["astar-po", "flat"], t["astar-norm", "flat"]
        print(f"  best of {args.repeat}: astar-norm {flat_norm * 1e3:7.2f} ms, astar-po {flat_po * 1e3:7.2f} ms "
              f"(flat kernel, the planner's), ratio po/norm = {flat_po / flat_norm:.2f}")
        for kernel in ("front", "tree", "reference", "counted"):
            tn, tp = t["astar-norm", kernel], t["astar-po", kernel]
            print(f"  {kernel:9s} kernel: astar-norm {tn * 1e3:7.2f} ms, astar-po {tp * 1e3:7.2f} ms, po/norm "
                  f"{tp / tn:.2f}; flat / {kernel}: norm {flat_norm / tn:.2f}, po {flat_po / tp:.2f}")


if __name__ == "__main__":
    main()
