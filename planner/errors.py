"""Exceptions shared by the planner: bad input is an ``InputError`` (exit status 2 on the CLI)."""

from pathlib import Path


class InputError(ValueError):
    """Bad input: a malformed file, an invalid parameter, a start on an obstacle, ...

    The message is one line that names the problem; the command line prints it and exits 2.
    """


class FrontTooLarge(InputError):
    """A multi-objective search exceeded its memory bound (suggest ``--epsilon``)."""


def require_file(path: Path | str, what: str) -> Path:
    """``path`` as a ``Path`` when it names an existing file, else the one-line ``InputError``
    ``<what> <path> is a folder, not a file`` or ``... does not exist``."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{what} {path} is a folder, not a file")
    if not path.is_file():
        raise InputError(f"{what} {path} does not exist")
    return path
