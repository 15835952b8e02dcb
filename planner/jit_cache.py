"""Freshness of the numba caches of this project's kernels: a cached kernel is reused only while its
own source file and every project module it imports, directly or through others, are unchanged.

numba stamps a cache entry (``cache=True``) with the hash of the function's own file only. A
kernel compiles the helpers it inlines or calls from other modules into its own code, so after
such a module changes (an edit, or ``git pull`` on an editable install) the kernel's cache still
looks fresh and the old helper keeps running, silently (numba's documentation says that changes
in other files are not tracked). Here the stamp of a project function is instead a hash of the
source files of its module's import closure within the project's packages (:func:`source_stamp`):
any change there compiles the kernel again, once.

:func:`install` adds cache locators to numba that do this for the functions of the packages it is
given, in the places numba would use (``NUMBA_CACHE_DIR``, the package's ``__pycache__``, the
user-wide cache), and leaves every other function to numba's own locators. The closure is read
from the import statements of the sources (``from planner.x import``, ``import planner.x``, also
inside functions), so it can only over-approximate what a kernel uses.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import re
from pathlib import Path

import numba
from numba.core import caching

_IMPORT = re.compile(r"^\s*(?:from\s+([A-Za-z_][\w.]*)\s+import\s+(\([^)]*\)|[^#\n]+)|import\s+([^#\n]+))",
                     re.MULTILINE)

#: Claimed package folders (resolved) and the package names their closures follow.
_CLAIMS: dict[Path, tuple[Path, tuple[str, ...]]] = {}


@functools.cache
def module_file(name: str, root: Path) -> Path | None:
    """Source file of the module ``name`` (dotted) under ``root``: ``a/b.py`` or ``a/b/__init__.py``
    (resolved), or ``None``."""
    base = root.joinpath(*name.split("."))
    for p in (base.with_suffix(".py"), base / "__init__.py"):
        if p.is_file():
            return p.resolve()
    return None


def imported_modules(source: str, packages: tuple[str, ...]) -> set[str]:
    """Names of the modules of ``packages`` that ``source`` imports (``from a.b import c`` gives
    ``a.b`` and ``a.b.c``, which may be a module; names that are not files are dropped later)."""
    found: set[str] = set()
    for frm, names, plain in _IMPORT.findall(source):
        if frm:
            if frm.split(".")[0] not in packages:
                continue
            found.add(frm)
            for part in re.sub(r"#[^\n]*", "", names).strip("() \\\n").split(","):
                word = part.strip().split(" ")[0].strip("()")
                if word.isidentifier():
                    found.add(f"{frm}.{word}")
        else:
            for part in plain.split(","):
                word = part.strip().split(" ")[0]
                if word.split(".")[0] in packages:
                    found.add(word)
    return found


@functools.cache
def _direct(path: Path, root: Path, packages: tuple[str, ...]) -> tuple[Path, ...]:
    """Files of the modules ``path`` imports directly (with the packages on the way: ``a.b.c``
    imports ``a`` and ``a.b`` first)."""
    files: set[Path] = set()
    for name in imported_modules(path.read_text(encoding="utf-8", errors="replace"), packages):
        parts = name.split(".")
        for k in range(1, len(parts) + 1):
            f = module_file(".".join(parts[:k]), root)
            if f is not None:
                files.add(f)
    return tuple(sorted(files))


def closure(path: Path, root: Path, packages: tuple[str, ...]) -> list[Path]:
    """Source files of ``path`` and of every module of ``packages`` it imports, directly or not, sorted."""
    seen: set[Path] = set()
    todo = [path.resolve()]
    while todo:
        p = todo.pop()
        if p not in seen:
            seen.add(p)
            todo.extend(f for f in _direct(p, root, packages) if f not in seen)
    return sorted(seen, key=str)


@functools.cache
def _file_entry(path: Path, root: Path) -> bytes:
    """Hash of a source file's path relative to ``root`` and its contents."""
    name = str(path.relative_to(root) if path.is_relative_to(root) else path)
    return hashlib.sha256(name.encode() + b"\0" + path.read_bytes()).digest()


@functools.cache
def source_stamp(path: Path, root: Path, packages: tuple[str, ...]) -> str:
    """Hash of the contents (and the paths relative to ``root``) of :func:`closure`."""
    return hashlib.sha256(b"".join(sorted(_file_entry(f, root) for f in closure(path, root, packages)))).hexdigest()


def forget() -> None:
    """Drop what was read of the sources (they are read once per process; tests edit them)."""
    for f in (module_file, _direct, _file_entry, source_stamp):
        f.cache_clear()


def _claim(py_file: str) -> tuple[Path, tuple[str, ...]] | None:
    """``(root, packages followed)`` when ``py_file`` belongs to a claimed package, else ``None``."""
    try:
        p = Path(py_file).resolve()
    except OSError:
        return None
    for folder, claim in _CLAIMS.items():
        if p.is_relative_to(folder):
            return claim
    return None


def _numba_class(name: str) -> type | None:
    """numba's caching class ``name`` (public from numba 0.62 on, with a leading ``_`` before), or ``None``."""
    return getattr(caching, name, None) or getattr(caching, "_" + name, None)


class _ClosureStamp:
    """Mixin: a claimed function's stamp is :func:`source_stamp` of its file; other files are left
    to numba's locators (``from_function`` returns ``None``)."""

    _py_file: str

    def get_source_stamp(self) -> str:  # noqa: D102 - numba's interface
        claim = _claim(self._py_file)
        assert claim is not None
        return source_stamp(Path(self._py_file).resolve(), *claim)

    @classmethod
    def from_function(cls, py_func, py_file):  # noqa: ANN001, ANN206, D102 - numba's interface
        if _claim(py_file) is None:
            return None
        return super().from_function(py_func, py_file)


def _make_locators() -> tuple[type, ...]:
    """numba's three file-backed locators with the closure's stamp, in numba's order:
    ``NUMBA_CACHE_DIR`` when set, the package's ``__pycache__``, the user-wide cache (a package
    folder that is not writable); ``()`` when this numba lacks one of them."""
    made = []
    for name in ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator"):
        base = _numba_class(name)
        if base is None:
            return ()
        made.append(type(name.replace("CacheLocator", "Locator"), (_ClosureStamp, base),
                         {"__doc__": f"numba's ``{name}`` with the stamp of :func:`source_stamp`."}))
    return tuple(made)


LOCATORS = _make_locators()


def install(package_dir: Path, follow: tuple[str, ...]) -> bool:
    """Stamp the cached numba functions of the package in ``package_dir`` with the hash of their
    import closure over the packages ``follow`` (siblings of ``package_dir``); call it before the
    package's modules are imported (numba picks a function's locator when it is decorated).

    Returns False, with a logged warning, when this numba's caching has not the shape this module
    knows (then numba's own stamps apply: clear ``__pycache__/*.nb[ic]`` after changing a helper).
    """
    folder = Path(package_dir).resolve()
    impl = _numba_class("CacheImpl")
    current = getattr(impl, "_locator_classes", None)
    if not LOCATORS or not isinstance(current, list):
        logging.getLogger(__name__).warning(
            "numba %s: no cache stamps over import closures; after changing a helper module, delete "
            "__pycache__/*.nbi and *.nbc", numba.__version__)
        return False
    _CLAIMS[folder] = (folder.parent, tuple(follow))
    if current[: len(LOCATORS)] != list(LOCATORS):
        impl._locator_classes = [*LOCATORS, *(c for c in current if c not in LOCATORS)]
    return True
