"""``rover view FILE``: open a run's recording in the rerun viewer (or say why it cannot start).

The native viewer needs a display (``DISPLAY``, ``WAYLAND_DISPLAY`` or ``WAYLAND_SOCKET`` on
Linux). On a headless machine the command says so in one line and exits 1; ``--web`` serves the
recording to a browser instead (``rerun --web-viewer``, bound to localhost unless ``--bind`` says
otherwise) and prints the address that opens the recording (the viewer page with ``?url=`` naming
the gRPC server that holds the file). The rerun server runs in its own process group and is stopped
with ``rover view`` (Ctrl-C, SIGTERM, SIGHUP, or ``rover view`` dying: the kernel then sends it
SIGTERM). A missing file, or one that is not a rerun recording (its first message must decode), is
bad input (exit 2). A file that a running ``rover run`` is still writing (no footer yet) opens.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import subprocess
import sys
from pathlib import Path
from types import FrameType

from planner.errors import InputError
from sim.recording.rrdfile import web_viewer_url

HELP = "open a run's recording (.rrd) in the rerun viewer"

#: Environment variables through which the viewer's window system finds a display.
DISPLAY_VARIABLES = ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")

#: Signals that stop ``rover view`` and, with it, the rerun server it started.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``FILE [--web] [--bind ADDR] [--port PORT] [--grpc-port PORT]``."""
    parser.add_argument("file", type=Path, metavar="FILE", help="a recording, e.g. logs/mars_seed0_....rrd")
    parser.add_argument("--web", action="store_true",
                        help="serve the web viewer instead of opening a window (works headless)")
    parser.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                        help="address the web viewer and its gRPC server listen on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=9090, help="web viewer HTTP port (default 9090)")
    parser.add_argument("--grpc-port", type=int, default=9876,
                        help="port of the gRPC server that holds the recording for the web viewer (default 9876)")


def check_recording_file(path: Path) -> Path:
    """Return ``path`` if it names a rerun recording, else raise ``InputError``.

    The stream header and the first message are decoded
    (:func:`sim.recording.rrdfile.rrd_header_problem`), not the footer, so that a recording still
    being written can be watched.
    """
    from sim.recording.rrdfile import rrd_header_problem

    path = Path(path)
    if not path.exists():
        raise InputError(f"recording {path} does not exist")
    if not path.is_file():
        raise InputError(f"recording {path} is not a file")
    problem = rrd_header_problem(path)
    if problem is not None:
        raise InputError(f"recording {path} is {problem}")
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


def viewer_command(path: Path, web: bool = False, bind: str = "127.0.0.1", port: int = 9090,
                   grpc_port: int = 9876) -> list[str]:
    """The ``rerun`` command line that shows ``path`` (native window, or web viewer with ``web``).

    :func:`sim.recording.rrdfile.web_viewer_url` is the address that opens it in a browser.
    """
    from sim.recording.rrdfile import rerun_cli_command

    cmd = [*rerun_cli_command()]
    if web:
        cmd += ["--web-viewer", "--bind", bind, "--web-viewer-port", str(port), "--port", str(grpc_port)]
    return [*cmd, str(path)]


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """Ask the kernel to send this process SIGTERM when its parent dies (Linux), then start a group."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    os.setpgid(0, 0)


def run_viewer(cmd: list[str], grace_s: float = 3.0, env: dict[str, str] | None = None) -> int:
    """Run the viewer ``cmd`` until it exits or ``rover view`` is told to stop; stop all of it then.

    The viewer runs in its own process group, so stopping it stops whatever it started; on Ctrl-C,
    SIGTERM or SIGHUP the group gets SIGTERM, and SIGKILL after ``grace_s`` seconds. Returns the
    viewer's exit status (130/143/129 when stopped by a signal).
    """
    stopped: list[int] = []

    def stop(signum: int, _frame: FrameType | None) -> None:
        stopped.append(signum)
        raise _Stop

    in_main = sys.platform != "win32" and _is_main_thread()
    previous = {s: signal.signal(s, stop) for s in STOP_SIGNALS} if in_main else {}
    proc = None
    try:
        proc = subprocess.Popen(cmd, env=env, preexec_fn=_die_with_parent if in_main else None)  # noqa: PLW1509
        return proc.wait()
    except _Stop:
        return 128 + stopped[0]
    finally:
        for s in previous:  # no second interruption while the viewer is being stopped
            signal.signal(s, signal.SIG_IGN)
        if proc is not None:
            _stop_group(proc, grace_s)
        for s, handler in previous.items():
            signal.signal(s, handler)


class _Stop(Exception):
    """Raised by the signal handler of :func:`run_viewer`."""


def _is_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _stop_group(proc: subprocess.Popen[bytes], grace_s: float) -> None:
    """SIGTERM the viewer's process group, SIGKILL it after ``grace_s`` seconds."""
    try:
        pgid = os.getpgid(proc.pid)
    except ProcessLookupError:
        pgid = None
    if pgid is None or pgid == os.getpgrp():
        if proc.poll() is None:
            proc.terminate()
    else:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(pgid, signal.SIGTERM)
    try:
        proc.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        if pgid is not None and pgid != os.getpgrp():
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pgid, signal.SIGKILL)
        else:
            proc.kill()
        proc.wait()
    if pgid is not None and pgid != os.getpgrp():  # anything the viewer started and left behind
        with contextlib.suppress(ProcessLookupError):
            os.killpg(pgid, signal.SIGKILL)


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
    grpc_port = getattr(args, "grpc_port", 9876)
    cmd = viewer_command(path, args.web, args.bind, args.port, grpc_port)
    if args.web:
        print(f"rover view: serving {path}; open {web_viewer_url(args.bind, args.port, grpc_port)} "
              "(the page needs a few seconds; Ctrl-C to stop)", file=sys.stderr, flush=True)
    env = dict(os.environ)
    env.setdefault("RUST_LOG", "warn")  # the address above is what matters; not rerun's INFO lines
    try:
        return run_viewer(cmd, env=env)
    except FileNotFoundError:
        print(f"rover view: the rerun viewer ({cmd[0]}) is not installed: pip install 'rerun-sdk==0.41.*'",
              file=sys.stderr)
        return 1
