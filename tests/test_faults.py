"""Fault injection (issue 11): real signals to real subprocesses, a full disk, hostile sweep files.

Every case checks what the user sees: the exit status, one line on stderr and no traceback, the
files kept (a verified ``.rrd``, ``"complete": false`` JSON) and no process left behind.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from planner.errors import InputError
from sim import cli
from sim.experiments.reproduce.report import FIGURES_PENDING

POSIX = pytest.mark.skipif(not hasattr(os, "killpg"), reason="POSIX signals")


@pytest.fixture(autouse=True)
def _home(tmp_home) -> None:  # noqa: ANN001
    """rerun writes analytics under HOME: keep them in the temporary folder."""


@pytest.fixture(scope="module")
def big_map(tmp_path_factory) -> Path:  # noqa: ANN001
    """The issue's 1000 x 1000 map: astar takes a fraction of a second, astar-po many minutes."""
    n = 1000
    rng = np.random.default_rng(1)
    occ = rng.random((n, n)) < 0.2
    occ[:2, :2] = occ[-2:, -2:] = False
    y, x = np.mgrid[0:n, 0:n]
    path = tmp_path_factory.mktemp("maps") / "big1000.npz"
    np.savez(path, occupancy=occ, elevation=2 * np.sin(x / 37) + 1.5 * np.cos(y / 53))
    return path


class Rover:
    """``python -m sim.cli ARGS`` in its own session (a process group, as a terminal makes it)."""

    def __init__(self, *args: str, cwd: Path | None = None, env: dict[str, str] | None = None) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "sim.cli", *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, start_new_session=True, cwd=cwd,
                                     env={**os.environ, **(env or {})})
        self.err_lines: list[str] = []
        self._reader = threading.Thread(target=self._read_err, daemon=True)
        self._reader.start()

    def _read_err(self) -> None:
        for line in self.proc.stderr:
            self.err_lines.append(line)

    def wait_for_err(self, text: str, timeout: float = 120) -> None:
        t0 = time.monotonic()
        while not any(text in line for line in self.err_lines):
            if self.proc.poll() is not None:
                self._reader.join(timeout=10)
                assert any(text in line for line in self.err_lines), f"ended before {text!r}: {self.err_lines}"
                return
            assert time.monotonic() - t0 < timeout, f"no {text!r} within {timeout} s"
            time.sleep(0.02)

    def signal_group(self, sig: int) -> float:
        """Send ``sig`` to the process group; the seconds until the command ended."""
        t0 = time.monotonic()
        os.killpg(self.proc.pid, sig)
        self.proc.wait(timeout=60)
        return time.monotonic() - t0

    def finish(self) -> tuple[int, str, str]:
        out = self.proc.stdout.read()
        self.proc.wait(timeout=60)
        self._reader.join(timeout=10)
        return self.proc.returncode, out, "".join(self.err_lines)

    def live_group(self) -> list[int]:
        """Processes of the group still alive (zombies, waiting to be reaped by init, are dead)."""
        out = subprocess.run(["ps", "-e", "-o", "pid=,pgid=,stat="], capture_output=True, text=True).stdout
        return [int(p) for p, g, st in (line.split() for line in out.splitlines())
                if int(g) == self.proc.pid and not st.startswith("Z")]

    def kill(self) -> None:
        if self.proc.poll() is None or self.live_group():
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def no_traceback(err: str) -> None:
    assert "Traceback" not in err and "KeyboardInterrupt" not in err and "leaked" not in err, err


# ------------------------------------------------------------------------------------- item 1


@POSIX
@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_a_long_search_within_a_second(big_map: Path, sig: int, status: int) -> None:
    r = Rover("-vv", "plan", str(big_map), "-a", "astar", "-a", "astar-po", "--json")
    try:
        r.wait_for_err("astar: 1 path(s)")  # astar is done, astar-po has started (it takes minutes)
        time.sleep(1.0)
        t0 = time.monotonic()
        os.killpg(r.proc.pid, sig)
        r.wait_for_err("rover plan: ", timeout=10)
        answered = time.monotonic() - t0  # the message is out (interpreter shutdown follows)
        r.proc.wait(timeout=10)
        exited = time.monotonic() - t0
        code, out, err = r.finish()
        assert answered < 1.0 and exited < 3.0 and code == status, (answered, exited)
        last = [line for line in err.splitlines() if not line.startswith("DEBUG")]
        assert last == [f"rover plan: {'interrupted' if sig == signal.SIGINT else 'terminated (SIGTERM)'}; "
                        "finished: astar"]
        doc = json.loads(out)  # the finished search is kept
        assert doc["complete"] is False and [x["algorithm"] for x in doc["results"]] == ["astar"]
        assert doc["results"][0]["found"]
        no_traceback(err)
        time.sleep(0.3)
        assert r.live_group() == []  # the search's child is gone too
    finally:
        r.kill()


def test_time_limit_stops_a_search_and_keeps_the_others(big_map: Path) -> None:
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "sim.cli", "plan", str(big_map), "-a", "astar-po", "-a", "astar",
                        "--json", "--time-limit", "1.5"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and time.monotonic() - t0 < 60
    po, astar = json.loads(p.stdout)["results"]
    assert po["expansions"] > 100_000 and 1.5 <= po["time_s"] < 2.5  # it stopped itself, and says where
    assert p.stderr.splitlines() == ["rover plan: error: astar-po: stopped at the time limit of 1.5 s "
                                     f"(--time-limit) after {po['expansions']:,} expansions; no path"]
    assert not po["found"] and "time limit" in po["error"] and po["stopped"] == "time limit" and astar["found"]


def test_which_searches_stop_themselves_at_a_time_limit() -> None:
    from sim.experiments.workers import stops_itself, time_limit_message

    assert [stops_itself(a) for a in ("astar", "astar-norm", "astar-po", "pareto")] == [True, True, True, False]
    assert time_limit_message(2) == "stopped at the time limit of 2 s (--time-limit); no path"  # killed: unknown
    assert time_limit_message(2, 1234567) == ("stopped at the time limit of 2 s (--time-limit) after 1,234,567 "
                                              "expansions; no path")


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_time_limit_must_be_positive(value: str, capsys) -> None:  # noqa: ANN001
    assert cli.main(["plan", "paper-sim:0", "--time-limit", value]) == 2
    assert capsys.readouterr().err.startswith("rover plan: error: --time-limit must be a positive number")


def test_guarded_searches_equal_unguarded_ones() -> None:
    from planner.plan import plan_all, prepare
    from planner.scenarios import load_scenario
    from sim.experiments.workers import guarded_plan_all

    problem = prepare(load_scenario("paper-sim:3"), False)
    algorithms = ["astar", "astar-norm", "astar-po", "pareto"]
    a, b = plan_all(problem, algorithms), guarded_plan_all(problem, algorithms)
    assert [r.paths for r in a] == [r.paths for r in b]
    assert [r.expansions for r in a] == [r.expansions for r in b]


def test_a_search_error_in_the_child_is_raised_here() -> None:
    from planner.plan import prepare
    from planner.scenarios import load_scenario
    from sim.experiments.workers import guarded_plan_all

    problem = prepare(load_scenario("paper-sim:3"), False)
    with pytest.raises(InputError, match="unknown objective"):
        guarded_plan_all(problem, ["pareto"], {"pareto": {"objectives": ("length", "bogus")}})


@contextlib.contextmanager
def interrupted_at_the_end(ignore: bool = False) -> Iterator[None]:
    """Stands in for :func:`sim.experiments.workers.signals_blocked`: a Ctrl-C held back while
    processes fork, surfacing as the mask is restored."""
    yield
    raise KeyboardInterrupt


@POSIX
def test_a_ctrl_c_as_the_episode_workers_start_stops_them(monkeypatch: pytest.MonkeyPatch) -> None:
    """A Ctrl-C held back while the episode workers fork surfaces as the signal mask is restored:
    the pool is stopped there, not only once the exception (whose traceback holds the pool) is let go."""
    import multiprocessing

    from sim.experiments import workers

    monkeypatch.setattr(workers, "signals_blocked", interrupted_at_the_end)
    before = set(multiprocessing.active_children())
    with pytest.raises(KeyboardInterrupt) as caught:  # held, as a caller up the stack holds it
        workers.EpisodePool(2)
    assert set(multiprocessing.active_children()) - before == set(), caught.traceback[-1]


@POSIX
def test_a_ctrl_c_as_the_search_child_forks_stops_it(monkeypatch: pytest.MonkeyPatch) -> None:
    """The same for the search's child process: killed and reaped before the interrupt goes on."""
    from planner.plan import prepare
    from planner.scenarios import load_scenario
    from sim.experiments import workers

    forked = []
    fork = os.fork

    def recording_fork() -> int:
        pid = fork()
        if pid:
            forked.append(pid)
        return pid

    problem = prepare(load_scenario("paper-sim:3"), False)
    workers.warm_up(problem, "astar", {})
    monkeypatch.setattr(workers, "signals_blocked", interrupted_at_the_end)
    monkeypatch.setattr(os, "fork", recording_fork)
    with pytest.raises(workers.SearchInterrupted):
        workers.guarded_plan_all(problem, ["astar"])
    (pid,) = forked
    with pytest.raises(ChildProcessError):  # reaped: neither running nor a zombie
        os.waitpid(pid, os.WNOHANG)


# ------------------------------------------------------------------------------------- items 2 and 4


def _wait_for_plans(logs: Path, r: Rover, timeout: float = 180) -> Path:
    t0 = time.monotonic()
    while True:
        for f in logs.glob("*.json"):
            try:
                if json.loads(f.read_text()).get("plans"):
                    return f
            except (ValueError, OSError):
                pass
        assert r.proc.poll() is None, "".join(r.err_lines)
        assert time.monotonic() - t0 < timeout
        time.sleep(0.01)


@POSIX
@pytest.mark.parametrize("sig, status, delay", [(signal.SIGTERM, 143, 0.5), (signal.SIGINT, 130, 0.05),
                                                (signal.SIGINT, 130, 0.2)])
def test_a_signal_during_rover_run_keeps_verified_files(tmp_path: Path, sig: int, status: int,
                                                         delay: float) -> None:
    from sim.recording.rrdfile import verify_rrd

    logs = tmp_path / "logs"
    r = Rover("run", "paper-sim:2", "-a", "astar", "-a", "astar-po", "--jobs", "2", "--log-dir", str(logs))
    try:
        json_path = _wait_for_plans(logs, r)
        time.sleep(delay)  # the episode workers are starting (item 4: no traceback from them)
        elapsed = r.signal_group(sig)
        code, _, err = r.finish()
        assert code == status and elapsed < 5, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(
            f"rover run: {'interrupted' if sig == signal.SIGINT else 'terminated (SIGTERM)'} after "), err
        no_traceback(err)
        doc = json.loads(json_path.read_text())
        assert doc["complete"] is False and len(doc["plans"]) == 2
        assert verify_rrd(Path(doc["recording"])) is None  # the footer is there
        time.sleep(0.5)
        assert r.live_group() == []
    finally:
        r.kill()


_EMBEDDED_INTERRUPT = """
import ctypes, sys
import sim.cli

def interrupted_in_embedded_python(argv=None):
    run = ctypes.pythonapi.PyRun_String  # how MuJoCo's bindings run Python
    run.restype = ctypes.py_object
    run.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.py_object, ctypes.py_object]
    try:
        run(b"raise KeyboardInterrupt", 257, {}, {})
    except KeyboardInterrupt:
        print("rover run: interrupted", file=sys.stderr)
        return 130

sim.cli.main = interrupted_in_embedded_python
sys.exit(sim.cli.console_main())
"""


@POSIX
def test_a_ctrl_c_handled_after_embedded_python_exits_130(tmp_path: Path) -> None:
    """A ``KeyboardInterrupt`` raised in code run through ``PyRun_String`` (MuJoCo's bindings) and
    caught by the command still ends with status 130, not by SIGINT (CPython marks it unhandled:
    ``sim.cli._forget_handled_interrupt``), run as ``python -m`` runs ``sim.cli``."""
    (tmp_path / "embedded_interrupt.py").write_text(_EMBEDDED_INTERRUPT)
    r = subprocess.run([sys.executable, "-m", "embedded_interrupt"], capture_output=True, text=True, timeout=120,
                       cwd=tmp_path)
    assert r.returncode == 130 and r.stderr == "rover run: interrupted\n", (r.returncode, r.stderr)


@POSIX
def test_ctrl_c_while_two_processes_draw_the_figures(tmp_path: Path) -> None:
    """``rover reproduce --workers 2`` draws its figures in two forked processes (about a second:
    each imports matplotlib): a Ctrl-C then stops all of them within a second, one line, exit 130,
    and the rows and ``reproduce.json`` (written before the figures, saying they are missing) stay."""
    out = tmp_path / "out"
    r = Rover("reproduce", "--no-sim", "--environments", "0-3", "--workers", "2", "--out", str(out))
    try:
        t0 = time.monotonic()
        while not (out / "reproduce.json").exists():  # written just before the figures
            assert r.proc.poll() is None and time.monotonic() - t0 < 180, "".join(r.err_lines)
            time.sleep(0.01)
        elapsed = r.signal_group(signal.SIGINT)
        code, _, err = r.finish()
        assert code == 130 and elapsed < 2, err
        assert err.strip().splitlines() == ["rover reproduce: interrupted"], err
        assert (out / "rows.csv").is_file()
        doc = json.loads((out / "reproduce.json").read_text())  # the table is kept, and says what is missing
        assert doc["notes"][-1] == FIGURES_PENDING and doc["files"]["figures"] == [] and doc["table"]
        time.sleep(0.5)
        assert r.live_group() == []
    finally:
        r.kill()


# ------------------------------------------------------------------------------------- item 3


@POSIX
def test_sweep_workers_die_with_a_killed_parent(tmp_path: Path) -> None:
    sweep = tmp_path / "s.toml"
    sweep.write_text('algorithms = ["astar", "astar-po"]\nscenarios = ["paper-sim:0-79"]\nseeds = 50\n')
    r = Rover("sweep", str(sweep), "--out", str(tmp_path / "out"), "--workers", "2")
    try:
        t0 = time.monotonic()
        while not list((tmp_path / "out").glob("results-*.jsonl")) or len(r.live_group()) < 3:
            assert r.proc.poll() is None and time.monotonic() - t0 < 120, "".join(r.err_lines)
            time.sleep(0.05)
        assert len(r.live_group()) >= 3  # the parent and two workers
        r.proc.send_signal(signal.SIGKILL)
        r.proc.wait(timeout=10)
        t0 = time.monotonic()
        while r.live_group() and time.monotonic() - t0 < 2:
            time.sleep(0.05)
        assert r.live_group() == []
    finally:
        r.kill()


def test_sweep_workers_are_capped_at_the_items(tmp_path: Path, monkeypatch) -> None:  # noqa: ANN001
    from sim.experiments.sweep import SweepConfig, backends, make_spec, run_sweep

    seen = []
    real = backends.ProcessPoolExecutor
    monkeypatch.setattr(backends, "ProcessPoolExecutor", lambda max_workers, **kw: seen.append(max_workers)
                        or real(max_workers=max_workers, **kw))
    spec = make_spec("cap", [(["paper-sim:0-1"], [0], [None])], SweepConfig(("astar",)))
    assert run_sweep(spec, tmp_path, workers=8).computed == 2
    assert seen == [2]


# ------------------------------------------------------------------------------------- item 10


def _tiny_tmpfs(path: Path) -> bool:
    path.mkdir()
    if sys.platform != "linux" or os.geteuid() != 0:
        return False
    return subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(path)],
                          capture_output=True).returncode == 0


@pytest.mark.parametrize("no_log", [False, True])
def test_full_disk_is_one_line_and_leaves_no_temporary_file(tmp_path: Path, no_log: bool) -> None:
    tiny = tmp_path / "tiny"
    if not _tiny_tmpfs(tiny):
        pytest.skip("needs root to mount a 64 KiB tmpfs (test_enospc_in_the_json_writer simulates it)")
    try:
        if no_log:  # leave room for the first JSON write only
            (tiny / "filler").write_bytes(b"\0" * 60000)
        p = subprocess.run([sys.executable, "-m", "sim.cli", "run", "paper-sim:2", "-a", "astar", "--log-dir",
                            str(tiny), *(["--no-log"] if no_log else [])],
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 2, p.stderr
        (line,) = p.stderr.splitlines()
        assert line.startswith(f"rover run: error: no space left on {tiny} (writing ")
        assert not list(tiny.glob("*.tmp"))
    finally:
        subprocess.run(["umount", str(tiny)], check=False)


def test_enospc_in_the_json_writer(tmp_path: Path, monkeypatch) -> None:  # noqa: ANN001
    from sim.recording import runfiles

    def full(*args: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(runfiles.os, "replace", full)
    with pytest.raises(InputError, match=f"^no space left on {tmp_path} \\(writing run.json\\)$"):
        runfiles.write_json_atomic(tmp_path / "run.json", {"a": 1})
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------------- items 13, 14


def test_run_stems_are_claimed_exclusively(tmp_path: Path) -> None:
    from sim.recording.runfiles import claim_run_stem

    stems = [claim_run_stem(tmp_path, "mars", 0, when=1.5e9) for _ in range(3)]
    assert len(set(stems)) == 3 and stems[1] == stems[0] + "-2"
    assert all((tmp_path / f"{s}.json").is_file() for s in stems)


def test_rerun_off_creates_no_log_folder(tmp_path: Path, monkeypatch, capsys) -> None:  # noqa: ANN001
    monkeypatch.setenv("RERUN", "off")
    assert cli.main(["run", "paper-sim:0", "-a", "astar", "--log-dir", str(tmp_path / "new")]) == 2
    assert "RERUN=off" in capsys.readouterr().err and not (tmp_path / "new").exists()


def test_empty_objectives_are_refused(capsys) -> None:  # noqa: ANN001
    assert cli.main(["plan", "paper-sim:0", "-a", "pareto", "--objectives", ""]) == 2
    assert "objective" in capsys.readouterr().err
