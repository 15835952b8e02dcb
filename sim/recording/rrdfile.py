"""A recording file: where it goes, the rerun command line, and checking that a file is complete."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from sim.recording.runfiles import ensure_log_dir


def recording_path(log_dir: Path, stem: str) -> Path:
    """Path of a run's recording: ``<log_dir>/<stem>.rrd``, the folder created and checked.

    Parameters
    ----------
    log_dir
        The log folder (``--log-dir``, default :func:`sim.default_log_dir`).
    stem
        The run's file stem (:func:`sim.recording.runfiles.run_stem`).

    Raises
    ------
    InputError
        If the folder cannot be created or is not writable.
    """
    return ensure_log_dir(Path(log_dir)) / f"{stem}.rrd"


def package_version(name: str) -> str:
    """The installed version of a distribution, or ``not installed``."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"


def rerun_cli_command() -> list[str]:
    """Command that runs the rerun CLI of the installed rerun-sdk (the venv's first)."""
    exe = shutil.which("rerun", path=str(Path(sys.executable).parent))
    if exe is not None:
        return [exe]
    return [sys.executable, "-m", "rerun_cli"]


def verify_rrd(path: Path | str, timeout_s: float = 120.0) -> str | None:
    """Check a recording with ``rerun rrd verify`` (footer included).

    ``rerun rrd verify`` exits 0 on a file it cannot decode at all (it reports "0 files verified"),
    so the count in its report is checked too.

    Parameters
    ----------
    path
        The ``.rrd`` file.
    timeout_s
        Give up after this many seconds.

    Returns
    -------
    str or None
        ``None`` when the file verifies, else the reason (the CLI's last lines).
    """
    path = Path(path)
    if not path.is_file():
        return f"{path} does not exist"
    try:
        proc = subprocess.run(
            [*rerun_cli_command(), "rrd", "verify", str(path)],
            capture_output=True, text=True, timeout=timeout_s, check=False,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"rerun rrd verify could not run: {exc}"
    report = (proc.stderr + proc.stdout).strip()
    m = re.search(r"(\d+) files? verified without error", report)
    if proc.returncode == 0 and m is not None and int(m.group(1)) == 1:
        return None
    tail = " | ".join(line.strip() for line in report.splitlines()[-3:] if line.strip())
    return f"rerun rrd verify failed (exit {proc.returncode}): {tail or 'no output'}"
