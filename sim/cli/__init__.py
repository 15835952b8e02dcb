"""The ``rover`` command line: one sub-command per module ``sim/cli/<name>.py``.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int`` and imports anything heavy (MuJoCo, rerun) inside ``run``. Bad input
(``InputError``) is one line on stderr and exit status 2; Ctrl-C is one line and exit status 130,
SIGTERM the same with 143 (:func:`sim.cli.common.sigterm_as_interrupt`). A full disk is bad input
too (one line naming the folder, exit 2). No traceback reaches the user for any of these.
"""

from __future__ import annotations

import argparse
import ctypes
import errno
import gc
import importlib
import logging
import os
import signal
import sys
from collections.abc import Sequence

from planner.errors import InputError

#: ``RUST_LOG`` when unset: rerun's warnings, without the file writer's own report of a failed write.
RUST_LOG_DEFAULT = "warn,re_log_encoding::rrd=off,re_sdk::recording_stream=off"

#: Sub-commands in the order ``rover --help`` lists them.
COMMANDS = ("plan", "run", "calibrate", "view", "reproduce", "sweep")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (every available sub-command)."""
    parser = _Parser(prog="rover", description="Multi-objective rover path planning, checked in physics.")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-vv: debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"sim.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"sim.cli.{name}":
                continue
            raise
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rover`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.WARNING - 10 * min(args.verbose, 2),
        format="%(levelname)s %(name)s: %(message)s",
    )
    from sim.cli.common import sigterm_as_interrupt, stopped_by

    # rerun's file writer logs a full disk itself (three lines) before RunRecording.close turns it
    # into one InputError line; keep those writer logs out unless the user set RUST_LOG
    os.environ.setdefault("RUST_LOG", RUST_LOG_DEFAULT)

    try:
        with sigterm_as_interrupt():
            return int(args._run(args))
    except InputError as exc:
        print(f"rover {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        detail = "; ".join(str(a) for a in exc.args if str(a))
        what = "interrupted" if stopped_by["signal"] == signal.SIGINT else "terminated (SIGTERM)"
        detail = detail.replace("terminated (SIGTERM)", "").strip("; ")
        sep = " " if detail.startswith("after ") else "; "
        print(f"rover {args.command}: {what}" + (f"{sep}{detail}" if detail else ""), file=sys.stderr)
        return 128 + int(stopped_by["signal"])
    except BrokenPipeError:
        return 0
    except OSError as exc:
        if exc.errno == errno.ENOSPC:  # a full disk under a writer that does not say which file
            print(f"rover {args.command}: error: no space left on device"
                  + (f" ({exc.filename})" if exc.filename else ""), file=sys.stderr)
            return 2
        raise


def _forget_handled_interrupt() -> None:
    """Clear CPython's mark of an unhandled ``KeyboardInterrupt`` once :func:`main` has returned.

    CPython (``run_eval_code_obj`` in ``Python/pythonrun.c``) marks a ``KeyboardInterrupt`` that
    leaves code run through ``PyRun_String`` as unhandled even when a caller further up catches it,
    and at exit the interpreter then kills itself with SIGINT: exit status -2 instead of 130, after
    the one-line message. MuJoCo's bindings (``mujoco/_callbacks``) run Python that way, so a
    Ctrl-C that lands while they do (``rover run`` as its episode workers start, about one run in
    30 in ``tests/test_faults.py``; ``strace`` showed the process's own ``kill(getpid(), SIGINT)``
    47 ms after the signal) ended so. :func:`main` returned: nothing is unhandled. (A private
    global of CPython 3.11; where it does not exist, nothing is done.)"""
    try:
        ctypes.c_int.in_dll(ctypes.pythonapi, "_Py_UnhandledKeyboardInterrupt").value = 0
    except (ValueError, AttributeError):
        pass


def console_main() -> int:
    """The ``rover`` console script and ``python -m sim.cli``: :func:`main`, then the command's
    objects frozen out of the garbage collector (:func:`gc.freeze`) so that the interpreter's exit
    does not walk them (0.1-0.2 s after a sweep). Files are closed and ``atexit`` handlers run as
    before; in-process callers (tests) use :func:`main`, which leaves the collector alone. A
    handled Ctrl-C exits with its status, never by SIGINT (:func:`_forget_handled_interrupt`)."""
    status = main()
    _forget_handled_interrupt()
    gc.freeze()
    return status
