"""Names and writing of a run's output files under ``logs/`` (the ``.rrd`` and its ``.json``).

A run's stem is claimed by creating its ``.json`` exclusively (:func:`claim_run_stem`): two runs
started in the same millisecond get two stems, never one file. A write that fails (a full disk)
leaves no temporary file behind and is a one-line :class:`~planner.errors.InputError`
(:func:`write_error`).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import time
from pathlib import Path
from typing import Any

from planner.errors import InputError


def run_stem(scenario: str, seed: int, when: float | None = None) -> str:
    """File stem of a run: scenario slug, seed and a UTC timestamp with milliseconds, e.g.
    ``mars_seed0_20261213T052301-123`` (two runs started in the same second do not collide)."""
    slug = re.sub(r"[^A-Za-z0-9]+", "-", Path(scenario).stem if scenario.endswith((".npz", ".toml"))
                  else scenario).strip("-") or "scenario"
    t = time.time() if when is None else when
    stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime(t)) + f"-{int(t * 1000) % 1000:03d}"
    return f"{slug}_seed{seed}_{stamp}"


def claim_run_stem(log_dir: Path, scenario: str, seed: int, when: float | None = None) -> str:
    """A :func:`run_stem` whose ``<stem>.json`` this call created (empty; ``O_EXCL``) and whose
    ``<stem>.rrd`` does not exist: ``-2``, ``-3``, ... is appended when another run has the name.

    Raises
    ------
    InputError
        If the folder cannot be written (a full disk included).
    """
    base = run_stem(scenario, seed, when)
    for k in range(1, 1000):
        stem = base if k == 1 else f"{base}-{k}"
        if (Path(log_dir) / f"{stem}.rrd").exists():
            continue
        try:
            os.close(os.open(Path(log_dir) / f"{stem}.json", os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644))
        except FileExistsError:
            continue
        except OSError as exc:
            raise write_error(Path(log_dir) / f"{stem}.json", exc) from None
        return stem
    raise InputError(f"log folder {log_dir}: too many runs named {base}")


def write_error(path: Path, exc: OSError) -> InputError:
    """The one-line error of a failed write of ``path`` (``no space left on <folder>`` for ENOSPC)."""
    path = Path(path)
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return InputError(f"no space left on {path.parent} (writing {path.name})")
    return InputError(f"cannot write {path}: {exc.strerror or exc}")


def disk_full(folder: Path) -> bool:
    """Whether the file system of ``folder`` has no block left for this user."""
    try:
        st = os.statvfs(folder)
    except OSError:
        return False
    return st.f_bavail * st.f_frsize < 16384


def ensure_log_dir(path: Path) -> Path:
    """Create the log folder if needed and check it is writable (``InputError`` otherwise)."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"log folder {path} cannot be created: {exc.strerror}") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise InputError(f"log folder {path} is not writable")
    return path


def write_json_atomic(path: Path, document: dict[str, Any]) -> None:
    """Write a JSON document so that the file is always either the old or the new version.

    Raises
    ------
    InputError
        If it cannot be written (:func:`write_error`); the temporary file is removed.
    """
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    text = json.dumps(document, indent=2, allow_nan=False) + "\n"
    try:
        with open(tmp, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise write_error(path, exc) from None
