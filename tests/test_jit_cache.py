"""The numba caches of project kernels follow their whole import closure (planner.jit_cache)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from planner import jit_cache
from planner.jit_cache import closure, imported_modules, source_stamp


def _tree(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        p = root / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)


def test_imports_of_the_followed_packages_only() -> None:
    src = ("import numpy as np\nfrom pkg.b import f, g as h\nimport pkg.c, os\n"
           "def x():\n    from pkg import d  # inside a function too\n"
           "from pkg.e import (\n    u,  # a comment\n    v as w,\n)\n")
    assert imported_modules(src, ("pkg",)) == {"pkg.b", "pkg.b.f", "pkg.b.g", "pkg.c", "pkg", "pkg.d",
                                               "pkg.e", "pkg.e.u", "pkg.e.v"}


def test_closure_and_stamp_follow_imports_through_modules(tmp_path: Path) -> None:
    _tree(tmp_path, {"pkg/__init__.py": "", "pkg/a.py": "from pkg.b import f\n",
                     "pkg/b.py": "from pkg import c\nf = 1\n", "pkg/c.py": "x = 1\n", "pkg/d.py": "y = 1\n",
                     "other/e.py": ""})
    a = tmp_path / "pkg" / "a.py"
    names = [p.name for p in closure(a, tmp_path, ("pkg",))]
    assert names == ["__init__.py", "a.py", "b.py", "c.py"]
    s0 = source_stamp(a, tmp_path, ("pkg",))
    (tmp_path / "pkg" / "d.py").write_text("y = 2\n")  # not imported by a
    jit_cache.forget()
    assert source_stamp(a, tmp_path, ("pkg",)) == s0
    (tmp_path / "pkg" / "c.py").write_text("x = 2\n")  # imported through b
    jit_cache.forget()
    assert source_stamp(a, tmp_path, ("pkg",)) != s0


def test_project_kernels_use_the_closure_stamp() -> None:
    from planner.po_flat import flat_slice

    loc = flat_slice._cache._impl.locator
    assert isinstance(loc, jit_cache.LOCATORS)
    pool = Path(jit_cache.__file__).parent / "po_flat_pool.py"  # the inlined helpers' module
    assert pool.resolve() in closure(Path(flat_slice.py_func.__code__.co_filename), pool.parent.parent, ("planner",))


_RUN = """
import sys
sys.path.insert(0, sys.argv[1])
from pathlib import Path
from planner.jit_cache import install
install(Path(sys.argv[1]) / "pkgx", ("pkgx",))
from pkgx.kern import k
print(k(1), len(k.stats.cache_hits))
"""


def test_a_cached_kernel_is_compiled_again_when_an_inlined_helper_changes(tmp_path: Path) -> None:
    """With numba's own stamp (the kernel's file only) the second run would print the old helper's 2."""
    _tree(tmp_path, {
        "pkgx/__init__.py": "",
        "pkgx/helper.py": "from numba import njit\n\n@njit(inline='always')\ndef h(x):\n    return x + 1\n",
        "pkgx/kern.py": ("from numba import njit\nfrom pkgx.helper import h\n\n"
                         "@njit(cache=True)\ndef k(x):\n    return h(x)\n"),
    })

    def run() -> tuple[int, int]:
        out = subprocess.run([sys.executable, "-c", _RUN, str(tmp_path)], capture_output=True, text=True, check=True)
        value, hits = out.stdout.split()
        return int(value), int(hits)

    assert run() == (2, 0)  # compiled and cached
    assert run() == (2, 1)  # loaded from the cache
    (tmp_path / "pkgx" / "helper.py").write_text(
        "from numba import njit\n\n@njit(inline='always')\ndef h(x):\n    return x + 10\n")
    assert run() == (11, 0)  # the helper changed: compiled again
    assert run() == (11, 1)


def test_an_unknown_numba_caching_leaves_numbas_stamps_with_a_warning(monkeypatch, tmp_path: Path, caplog) -> None:  # noqa: ANN001
    monkeypatch.setattr(jit_cache, "LOCATORS", ())
    claims = dict(jit_cache._CLAIMS)
    with caplog.at_level("WARNING", logger="planner.jit_cache"):
        assert jit_cache.install(tmp_path, ("pkg",)) is False
    assert jit_cache._CLAIMS == claims and "no cache stamps over import closures" in caplog.text
