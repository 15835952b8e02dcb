"""Exceptions shared by the planner: bad input is an ``InputError`` (exit status 2 on the CLI)."""

from pathlib import Path


class InputError(ValueError):
    """Bad input: a malformed file, an invalid parameter, a start on an obstacle, ...

    The message is one line that names the problem; the command line prints it and exits 2.
    """


class FrontTooLarge(InputError):
    """A multi-objective search exceeded its memory bound (suggest ``--epsilon``)."""


class SearchStopped(InputError):
    """A single-path search stopped before it finished: its time limit passed or the caller's
    ``should_stop()`` returned true (checked between bounded slices of the search, ~0.05 s apart).

    ``reason`` is ``"time limit"`` or ``"stopped"``; ``expansions`` and ``elapsed_s`` say how far it got.
    """

    def __init__(self, message: str, reason: str, expansions: int, elapsed_s: float) -> None:
        super().__init__(message)
        self.reason = reason
        self.expansions = expansions
        self.elapsed_s = elapsed_s


def require_file(path: Path | str, what: str) -> Path:
    """``path`` as a ``Path`` when it names an existing file, else the one-line ``InputError``
    ``<what> <path> is a folder, not a file`` or ``... does not exist``."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{what} {path} is a folder, not a file")
    if not path.is_file():
        raise InputError(f"{what} {path} does not exist")
    return path
