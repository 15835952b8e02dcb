"""Names and writing of a run's output files under ``logs/`` (the ``.rrd`` and its ``.json``)."""

from __future__ import annotations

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
    """Write a JSON document so that the file is always either the old or the new version."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(document, indent=2, allow_nan=False) + "\n")
    os.replace(tmp, path)
