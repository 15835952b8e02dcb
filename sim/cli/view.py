"""``rover view FILE``: open a run's recording in the rerun viewer (or say why it cannot start).

The native viewer needs a display (``DISPLAY``, ``WAYLAND_DISPLAY`` or ``WAYLAND_SOCKET`` on
Linux). On a headless machine the command says so in one line and exits 1; ``--web`` serves the
recording to a browser instead (``rerun --web-viewer``, bound to localhost unless ``--bind`` says
otherwise). A missing file, or one that is not a rerun recording, is bad input (exit 2). A file that
a running ``rover run`` is still writing (no footer yet) opens, and the viewer follows it.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from planner.errors import InputError

HELP = "open a run's recording (.rrd) in the rerun viewer"

#: First bytes of a rerun recording or blueprint file (``RRF2`` in rerun 0.41; older ``RRF0/1``).
RRD_MAGIC = b"RRF"

#: Environment variables through which the viewer's window system finds a display.
DISPLAY_VARIABLES = ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``FILE [--web] [--bind ADDR] [--port PORT]``."""
    parser.add_argument("file", type=Path, metavar="FILE", help="a recording, e.g. logs/mars_seed0_....rrd")
    parser.add_argument("--web", action="store_true",
                        help="serve the web viewer instead of opening a window (works headless)")
    parser.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                        help="address the web viewer listens on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=9090, help="web viewer HTTP port (default 9090)")


def check_recording_file(path: Path) -> Path:
    """Return ``path`` if it names a rerun recording, else raise ``InputError``.

    Only the file's first bytes are checked (not its footer), so that a recording still being
    written can be watched.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"recording {path} does not exist")
    if not path.is_file():
        raise InputError(f"recording {path} is not a file")
    try:
        with path.open("rb") as fh:
            head = fh.read(len(RRD_MAGIC))
    except OSError as exc:
        raise InputError(f"recording {path} cannot be read: {exc.strerror}") from None
    if head != RRD_MAGIC:
        kind = "empty" if not head else "not a rerun recording (.rrd)"
        raise InputError(f"recording {path} is {kind}")
    return path


def headless_reason(environ: dict[str, str] | None = None, platform: str | None = None) -> str | None:
    """Why no native viewer window can open here, or ``None`` when one can.

    Parameters
    ----------
    environ
        The environment to inspect (default ``os.environ``).
    platform
        ``sys.platform`` to assume (default the running one); only Linux and the BSDs need an X11
        or Wayland display.
    """
    env = os.environ if environ is None else environ
    plat = sys.platform if platform is None else platform
    if not plat.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        return None
    if any(env.get(name) for name in DISPLAY_VARIABLES):
        return None
    return "no display (DISPLAY, WAYLAND_DISPLAY and WAYLAND_SOCKET are unset: headless machine)"


def viewer_command(path: Path, web: bool = False, bind: str = "127.0.0.1", port: int = 9090) -> list[str]:
    """The ``rerun`` command line that shows ``path`` (native window, or web viewer with ``web``)."""
    from sim.recording.rrdfile import rerun_cli_command

    cmd = [*rerun_cli_command()]
    if web:
        cmd += ["--web-viewer", "--bind", bind, "--web-viewer-port", str(port)]
    return [*cmd, str(path)]


def run(args: argparse.Namespace) -> int:
    """Open the recording; returns the viewer's exit status (1 when no viewer can start)."""
    path = check_recording_file(args.file)
    if not args.web:
        reason = headless_reason()
        if reason is not None:
            print(f"rover view: cannot open a viewer window: {reason}; use `rover view --web {path}` "
                  f"and a browser, or copy the file to a machine with a display and run `rerun {path}`",
                  file=sys.stderr)
            return 1
    cmd = viewer_command(path, args.web, args.bind, args.port)
    if args.web:
        print(f"rover view: serving {path} at http://{args.bind}:{args.port} (Ctrl-C to stop)", file=sys.stderr)
    try:
        return subprocess.run(cmd, check=False).returncode
    except FileNotFoundError:
        print(f"rover view: the rerun viewer ({cmd[0]}) is not installed: pip install 'rerun-sdk==0.41.*'",
              file=sys.stderr)
        return 1
