"""Read-only views of the kernels' input arrays: one compiled version of each kernel.

numba types a read-only array apart from a writable one of the same dtype and layout, and compiles
(and caches, and loads) a kernel once per combination it is called with. The planner's tables
are read-only (:mod:`planner.objectives`), while warm-ups, tests and API users build writable
arrays: each kernel compiled twice, the warm-up's version never used by the real searches (so
their first run on a cold cache compiled inside the timed search). The entry points therefore
hand every input array to the kernels as :func:`readonly` views.
"""

from __future__ import annotations

import numpy as np


def readonly(a: np.ndarray, dtype: type | None = None) -> np.ndarray:
    """``a`` as a contiguous array (of ``dtype``, when given) that cannot be written: ``a`` itself
    when it is that already, else a read-only view, copied only for the layout or the dtype."""
    a = np.ascontiguousarray(a, dtype=dtype)
    if not a.flags.writeable:
        return a
    v = a.view()
    v.flags.writeable = False
    return v
