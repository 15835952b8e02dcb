"""Reading a TOML input file (scenario, sweep) with every failure as a one-line ``InputError``."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from planner.errors import InputError, require_file


def read_toml(path: Path | str, what: str) -> dict[str, Any]:
    """Parse the TOML file ``path``.

    Parameters
    ----------
    path
        The file.
    what
        What the file is, for the message (``"scenario file"``, ``"sweep file"``).

    Returns
    -------
    dict
        The parsed document.

    Raises
    ------
    InputError
        When the file is missing, a folder, unreadable, not UTF-8 or not valid TOML.
    """
    path = require_file(path, what)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{what} {path} cannot be read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{what} {path} is not valid TOML: {exc}") from None
