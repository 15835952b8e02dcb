"""rover-pareto planner: layered grid costmaps and single- and multi-objective path search.

Pure NumPy/SciPy/numba. This package never imports ``sim``, ``mujoco`` or ``rerun``.
"""

__version__ = "0.1.0"

from pathlib import Path as _Path

from planner.jit_cache import install as _install_cache_stamps

_install_cache_stamps(_Path(__file__).parent, ("planner",))  # before any kernel is decorated
