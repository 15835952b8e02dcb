"""Shared fixtures and the hypothesis profile."""

from __future__ import annotations

import os
import signal

import pytest
from hypothesis import settings

# The signal tests send SIGINT to the suite and to `rover` children. A shell that starts the suite
# in the background without job control (`cmd &` in a script, nohup) leaves SIGINT ignored, which
# Python and every child inherit (Python then installs no KeyboardInterrupt handler): put Python's
# handler back, so the children start with the default disposition too.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# CI runs the property tests on a fixed sequence of examples (same inputs every run); locally they
# explore new examples each time.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture
def tmp_home(tmp_path, monkeypatch):  # noqa: ANN001, ANN201
    """Keep tools that write under HOME (rerun analytics) inside a temporary folder."""
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    return tmp_path
