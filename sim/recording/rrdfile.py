"""A recording file: where it goes (and where else it streams: live viewing), the rerun command
line, the web viewer's address, and checking that a file is a recording and is complete."""

from __future__ import annotations

import argparse
import importlib.util
import re
import shutil
import struct
import subprocess
import sys
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from urllib.parse import quote

from planner.errors import InputError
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
    """Command that runs the rerun CLI of the installed rerun-sdk.

    The ``rerun`` binary inside the ``rerun_cli`` package when it is there (one process, not the
    Python wrapper that starts it), else the venv's ``rerun`` script, else ``python -m rerun_cli``.
    """
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin is not None:
        binary = Path(spec.origin).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
        if binary.is_file():
            return [str(binary)]
    exe = shutil.which("rerun", path=str(Path(sys.executable).parent))
    if exe is not None:
        return [exe]
    return [sys.executable, "-m", "rerun_cli"]


def _url_host(bind: str) -> str:
    """The host a browser on this machine uses to reach a server bound to ``bind``."""
    if bind in ("", "0.0.0.0", "::", "[::]"):
        return "127.0.0.1"
    return f"[{bind}]" if ":" in bind and not bind.startswith("[") else bind


def web_viewer_url(bind: str = "127.0.0.1", port: int = 9090, grpc_port: int = 9876) -> str:
    """The address that opens a served recording in a browser (not rerun's bare welcome page).

    The web viewer's page on ``port`` with ``?url=`` naming the gRPC server on ``grpc_port``
    that holds the recording (``rerun --web-viewer FILE``, or a run's ``--serve-web``).

    >>> web_viewer_url()
    'http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy'
    """
    host = _url_host(bind)
    return f"http://{host}:{port}/?url=" + quote(f"rerun+http://{host}:{grpc_port}/proxy", safe="")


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


#: Magic bytes of a rerun stream (``RRF2`` in rerun 0.41; ``RRF0``/``RRF1`` in older files).
RRD_MAGICS = (b"RRF0", b"RRF1", b"RRF2")

#: Message kinds in an RRF2 stream: 0 ends the stream (the footer follows); 1 store info, 2 Arrow
#: data, 3 blueprint activation.
_END_KIND = 0
_MESSAGE_KINDS = (1, 2, 3)


def rrd_header_problem(path: Path | str) -> str | None:
    """What is wrong with the start of a recording, or ``None`` when it decodes as a rerun stream.

    Decodes the 12-byte stream header (magic, rerun version, encoding options) and walks the
    message headers (kind and length, 16 bytes each) up to the end-of-stream marker, without
    decompressing anything. A last message cut short is allowed (a file still being written); a
    first message that is missing or cut short, an unknown message kind or a length beyond the end
    of the file is not. Cheap (seeks only), so it suits ``rover view`` before starting a viewer;
    :func:`verify_rrd` checks the whole file, footer included.

    Returns
    -------
    str or None
        e.g. ``"empty"``, ``"not a rerun recording (.rrd): ..."``, or ``None``.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        with path.open("rb") as fh:
            head = fh.read(12)
            if not head:
                return "empty"
            bad = _stream_header_problem(head)
            if bad is not None:
                return f"not a rerun recording (.rrd): {bad}"
            if head[:4] != b"RRF2":
                return None  # an older stream format: the magic and version are all we decode
            offset, messages = 12, 0
            while offset + 16 <= size:
                fh.seek(offset)
                kind, length = struct.unpack("<QQ", fh.read(16))
                if kind == _END_KIND and messages:
                    return None
                if kind not in _MESSAGE_KINDS:
                    return f"not a rerun recording (.rrd): unknown message kind {kind} at byte {offset}"
                end = offset + 16 + length
                if end > size:
                    if messages == 0:
                        return "not a rerun recording (.rrd): its first message is cut short"
                    return None  # the last message is still being written
                offset, messages = end, messages + 1
    except OSError as exc:
        return f"unreadable: {exc.strerror or exc}"
    if messages == 0:
        return "not a rerun recording (.rrd): it has a header but no message"
    return None


def _stream_header_problem(head: bytes) -> str | None:
    if len(head) < 12:
        return f"{len(head)} bytes, shorter than a stream header"
    if head[:4] not in RRD_MAGICS:
        return f"it starts with {head[:4]!r}, not RRF2"
    major, minor = head[4], head[5]
    compression, serializer = head[8], head[9]
    if major != 0 or minor == 0:
        return f"bad rerun version {major}.{minor}.{head[6]} in its header"
    if compression not in (0, 1) or serializer not in (1, 2) or head[10:12] != b"\0\0":
        return "bad encoding options in its header"
    return None


#: Where ``--connect`` streams to without an address (a ``rerun`` viewer started with no arguments).
DEFAULT_CONNECT_URL = "rerun+http://127.0.0.1:9876/proxy"


@dataclass(frozen=True)
class LiveViewing:
    """Where a recording goes besides its file, while the run goes.

    Attributes
    ----------
    connect
        gRPC address of a running viewer to stream to (``rerun+http://HOST:PORT/proxy``), or ``None``.
    serve_web
        Host a gRPC server (on ``bind``:``grpc_port``) and the web viewer (on ``web_port``; rerun
        serves its page on every interface) in this process.
    """

    connect: str | None = None
    serve_web: bool = False
    web_port: int = 9090
    grpc_port: int = 9876
    bind: str = "127.0.0.1"

    @property
    def url(self) -> str | None:
        """The address that opens the served run in a browser (``serve_web``), else ``None``."""
        return web_viewer_url(self.bind, self.web_port, self.grpc_port) if self.serve_web else None


def add_live_arguments(parser: argparse.ArgumentParser) -> None:
    """``--connect [ADDR]``, ``--serve-web``, ``--web-port``, ``--grpc-port`` (as ``rr.script_add_args``)."""
    group = parser.add_argument_group("live viewing (the .rrd file is written as well)")
    group.add_argument("--connect", nargs="?", const=DEFAULT_CONNECT_URL, default=None, metavar="ADDR",
                       help="stream the recording to a running rerun viewer while the run goes "
                       f"(default address {DEFAULT_CONNECT_URL}; start a viewer with `rerun`)")
    group.add_argument("--serve-web", action="store_true",
                       help="serve the recording to a browser while the run goes (prints the address; "
                       "episodes appear as they finish)")
    group.add_argument("--web-port", type=int, default=9090, metavar="PORT",
                       help="web viewer HTTP port of --serve-web (default 9090)")
    group.add_argument("--grpc-port", type=int, default=9876, metavar="PORT",
                       help="port of the gRPC server of --serve-web (default 9876)")


def live_from_args(args: argparse.Namespace) -> LiveViewing | None:
    """The :class:`LiveViewing` the flags of :func:`add_live_arguments` ask for, or ``None``."""
    connect = getattr(args, "connect", None)
    serve_web = bool(getattr(args, "serve_web", False))
    if connect is None and not serve_web:
        return None
    if connect is not None and not connect.startswith(("rerun://", "rerun+http://", "rerun+https://")):
        if connect.isdigit():
            connect = f"rerun+http://127.0.0.1:{connect}/proxy"
        elif "://" not in connect:
            connect = f"rerun+http://{connect}/proxy"
        else:
            raise InputError(f"--connect {connect}: the address must be rerun+http://HOST:PORT/proxy, HOST:PORT "
                             "or a port")
    return LiveViewing(connect=connect, serve_web=serve_web, web_port=getattr(args, "web_port", 9090),
                       grpc_port=getattr(args, "grpc_port", 9876))
