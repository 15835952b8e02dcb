"""Kernels take their map inputs read-only, whoever builds them: one compiled version each."""

from __future__ import annotations

import numpy as np
from helpers import random_scenario

from planner.astar_po import MODE_NORM, FlatSearch, kernel_inputs
from planner.boa_kernel import boa_kernel
from planner.plan import plan, prepare
from planner.po_flat import flat_slice
from planner.readonly import readonly


def test_readonly_is_a_view_and_leaves_the_callers_array_writable() -> None:
    a = np.arange(6.0)
    v = readonly(a)
    assert not v.flags.writeable and a.flags.writeable and np.shares_memory(a, v)
    assert readonly(v) is v
    i = readonly(np.arange(4), np.int32)  # a dtype: converted (a copy), then frozen
    assert i.dtype == np.int32 and not i.flags.writeable


def test_writable_inputs_and_the_planners_tables_share_one_compiled_kernel() -> None:
    problem = prepare(random_scenario(12, 12, 5, obstacle_fraction=0.1, relief_m=2.0, sun=None))
    args = kernel_inputs(problem)
    writable = tuple(np.array(a) if isinstance(a, np.ndarray) else a for a in args)
    assert all(a.flags.writeable for a in writable[:5])
    FlatSearch(*writable, MODE_NORM).run_to_end()
    FlatSearch(*args, MODE_NORM).run_to_end()
    plan(problem, "pareto", objectives=("length", "climb"))  # its warm-up, then the planner's tables
    for kernel in (flat_slice, boa_kernel):
        assert kernel.signatures and all(sig[0].mutable is False for sig in kernel.signatures), kernel.signatures
