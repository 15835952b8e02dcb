"""Sweeps: same rows whatever the backend and worker count, resume after an interruption, bad input."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from planner.errors import InputError
from sim.cli import main
from sim.experiments.sweep import (
    RAY_MISSING,
    Item,
    SweepConfig,
    load_results,
    load_sweep,
    make_spec,
    natural_key,
    run_item,
    run_sweep,
)


def tiny_map(path: Path, seed: int) -> str:
    """A 5 x 7 map with a wall to drive around (fast to simulate)."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((5, 7), dtype=bool)
    occ[2, 1:4] = True
    np.savez(path, occupancy=occ, elevation=rng.random((5, 7)) * 0.3, cell_size_m=np.float64(1.0))
    return str(path)


@pytest.fixture(scope="module")
def maps(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    d = tmp_path_factory.mktemp("maps")
    return [tiny_map(d / f"m{k}.npz", k) for k in range(2)]


def plan_spec(maps: list[str]):  # noqa: ANN201
    grid = [(["paper-sim:0-2"], [0], [None]), (maps, [0], [70.0, 250.0])]
    return make_spec("t", grid, SweepConfig(("astar", "astar-po", "pareto")))


def sim_spec(maps: list[str]):  # noqa: ANN201
    return make_spec("s", [(maps, [0], [70.0])], SweepConfig(("astar",), simulate=True))


def identity(outcome) -> list[dict]:  # noqa: ANN001
    return [r.identity() for r in outcome.rows]


@pytest.fixture
def reference(maps: list[str], tmp_path_factory: pytest.TempPathFactory) -> dict:
    """One-worker (in-process) runs of the planning and the simulation sweeps.

    Computed afresh for every test that compares against it: workers import the code on disk, so a
    reference computed long before could meet code edited in the meantime.
    """
    d = tmp_path_factory.mktemp("ref")
    return {"plan": identity(run_sweep(plan_spec(maps), d / "plan", workers=1)),
            "sim": identity(run_sweep(sim_spec(maps), d / "sim", workers=1))}


def test_one_and_two_workers_give_the_same_sorted_rows(maps: list[str], reference: dict, tmp_path: Path) -> None:
    spec = plan_spec(maps)
    ids = [r["item_id"] for r in reference["plan"]]
    assert ids == sorted(ids, key=natural_key)
    assert len(reference["plan"]) == 3 * len(spec.items)
    assert [r["algorithm"] for r in reference["plan"][:3]] == ["astar", "astar-po", "pareto"]
    sim = reference["sim"]
    assert len(sim) == 2 and all(r["sim_outcome"] == "reached" and r["sim_energy_j"] > 0 for r in sim)
    assert identity(run_sweep(plan_spec(maps), tmp_path / "plan", workers=2)) == reference["plan"]
    assert identity(run_sweep(sim_spec(maps), tmp_path / "sim", workers=2)) == reference["sim"]


def test_ray_backend_gives_the_same_rows(maps: list[str], reference: dict, tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        assert identity(run_sweep(plan_spec(maps), tmp_path / "plan", workers=2, backend="ray")) == reference["plan"]
        assert identity(run_sweep(sim_spec(maps), tmp_path / "sim", workers=2, backend="ray")) == reference["sim"]
    finally:
        ray.shutdown()


def test_same_item_same_record() -> None:
    cfg = SweepConfig(("astar-norm", "pareto"))
    a, b = (run_item(Item("paper-sim:5", 3), cfg) for _ in range(2))
    strip = [{k: v for k, v in r.items() if k != "time_s"} for r in a["rows"]]
    assert strip == [{k: v for k, v in r.items() if k != "time_s"} for r in b["rows"]]
    assert a["paths"] == b["paths"]


class Stop:
    """A progress callback that interrupts the sweep after ``n`` finished items."""

    def __init__(self, n: int) -> None:
        self.n, self.seen = n, 0

    def __call__(self, done: int, total: int, item_id: str | None) -> None:
        if item_id is not None:
            self.seen += 1
            if self.seen >= self.n:
                raise KeyboardInterrupt


@pytest.mark.parametrize("workers", [1, 2])
def test_interrupted_sweep_resumes_without_redoing(workers: int, tmp_path: Path) -> None:
    spec = make_spec("r", [(["paper-sim:10-15"], [0], [None])], SweepConfig(("astar", "astar-po")))
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path, workers=workers, progress=Stop(2))
    path = next(tmp_path.glob("results-*.jsonl"))
    kept = load_results(path, spec.config)
    assert len(kept) >= 2
    with path.open("a") as fh:  # a killed run may leave half a line
        fh.write('{"fingerprint": "x", "id": "paper')
    computed: list[str] = []
    out = run_sweep(spec, tmp_path, workers=1, progress=lambda d, t, i: computed.append(i) if i else None)
    assert out.reused == len(kept) and out.computed == len(spec.items) - len(kept)
    assert set(computed) == {it.id for it in spec.items} - set(kept)
    fresh = run_sweep(spec, tmp_path / "fresh", workers=1)
    assert identity(out) == identity(fresh)
    again = run_sweep(spec, tmp_path, workers=1)
    assert again.computed == 0 and again.reused == len(spec.items)


def test_another_configuration_writes_another_file(tmp_path: Path) -> None:
    grid = [(["paper-sim:0"], [0], [None])]
    a = run_sweep(make_spec("a", grid, SweepConfig(("astar",))), tmp_path)
    b = run_sweep(make_spec("b", grid, SweepConfig(("astar", "astar-po"))), tmp_path)
    assert a.results_path != b.results_path and b.computed == 1


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, message", [
    ("algorithms = [", "not valid TOML"),
    ('algorithms = ["astar"]\nscenarios = ["paper-sim:0"]\nbogus = 1\n', "unknown key(s) bogus"),
    ('algorithms = ["astra"]\nscenarios = ["paper-sim:0"]\n', "unknown algorithm 'astra'"),
    ('algorithms = ["astar"]\nscenarios = ["venus"]\n', "unknown scenario 'venus'"),
    ('algorithms = ["astar"]\nscenarios = ["paper-sim:99"]\n', "0..79"),
    ('algorithms = ["astar"]\nscenarios = ["paper-sim:0"]\nseeds = ["a"]\n', "seeds must be a list"),
    ('scenarios = ["paper-sim:0"]\n', "'algorithms' is missing"),
    ('algorithms = ["astar"]\n[[grid]]\nscenario = ["mars"]\n', "unknown key(s) in [[grid]] #1"),
    ('algorithms = ["astar"]\nscenarios = ["paper-sim:0"]\nsimulate = "yes"\n', "simulate must be true or false"),
])
def test_bad_sweep_file_is_one_line_input_error(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(InputError) as err:
        load_sweep(write(tmp_path / "s.toml", text))
    assert message in str(err.value) and "\n" not in str(err.value)


def test_cli_sweep_runs_and_bad_input_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = write(tmp_path / "s.toml", 'name = "x"\nalgorithms = ["astar", "astar-norm"]\n'
                 '[[grid]]\nscenarios = ["paper-sim:0-1"]\nseeds = 2\n')
    assert main(["sweep", str(good), "--workers", "1", "--out", str(tmp_path / "o")]) == 0
    rows = json.loads((tmp_path / "o" / "rows.json").read_text())["rows"]
    assert len(rows) == 8 and (tmp_path / "o" / "rows.csv").is_file()
    assert main(["sweep", str(write(tmp_path / "b.toml", "x = ")), "--out", str(tmp_path / "o")]) == 2
    blocker = write(tmp_path / "file", "")
    assert main(["sweep", str(good), "--workers", "1", "--out", str(blocker / "sub")]) == 2
    assert main(["sweep", str(tmp_path / "missing.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert all(line.startswith("rover sweep: error: ") for line in err) and len(err) == 3


def test_ray_missing_is_a_clear_input_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)
    spec = make_spec("m", [(["paper-sim:0"], [0], [None])], SweepConfig(("astar",)))
    with pytest.raises(InputError, match=r"pip install 'rover-pareto\[cluster\]'") as err:
        run_sweep(spec, tmp_path, backend="ray")
    assert str(err.value) == RAY_MISSING
    with pytest.raises(InputError, match="backend"):
        run_sweep(spec, tmp_path, backend="mpi")


def test_example_sweep_file_is_valid() -> None:
    spec = load_sweep(Path(__file__).resolve().parent.parent / "examples" / "sweep.toml")
    assert spec.items and spec.config.algorithms


def test_time_limit_keeps_the_finished_items(tmp_path: Path) -> None:
    spec = make_spec("l", [(["paper-sim:0-3"], [0], [None])], SweepConfig(("astar",)))
    part = run_sweep(spec, tmp_path, time_limit_s=0.0)
    assert part.computed == 1 and len(part.rows) == 1 and part.notes[0].startswith("partial: ")
    rest = run_sweep(spec, tmp_path)
    assert (rest.computed, rest.reused, rest.notes) == (3, 1, ())


# ----------------------------------------------------------------------- hostile sweep files (issue 11)


@pytest.mark.parametrize("text, message", [
    ('algorithms = ["astar"]\nscenarios = ["paper-sim:0"]\nseeds = 100000000\n', "more than the 100000 items"),
    ('algorithms = ["astar"]\nscenarios = ["paper-sim:0-79"]\nseeds = 2000\n', "more than 100000 items"),
    ('algorithms = ["astar"]\nscenarios = ["paper-sim:0-100000000"]\n', "more than 100000 scenarios"),
    ('name = "/../../../escaped_by_name"\nalgorithms = ["astar"]\nscenarios = ["paper-sim:0"]\n', "sweep name"),
    ('name = ".."\nalgorithms = ["astar"]\nscenarios = ["paper-sim:0"]\n', "sweep name"),
    ('name = "a/b"\nalgorithms = ["astar"]\nscenarios = ["paper-sim:0"]\n', "sweep name"),
])
def test_huge_grids_and_path_names_are_refused_at_once(tmp_path: Path, text: str, message: str) -> None:
    import time

    t0 = time.monotonic()
    with pytest.raises(InputError, match="^sweep file .*" if "name" in message else None) as err:
        load_sweep(write(tmp_path / "s.toml", text))
    assert message in str(err.value) and "\n" not in str(err.value) and time.monotonic() - t0 < 5


def test_escaping_name_writes_nothing_outside(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    work = tmp_path / "a" / "b" / "c"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    bad = write(work / "s.toml", 'name = "/../../../escaped_by_name"\nalgorithms = ["astar"]\n'
                'scenarios = ["paper-sim:0"]\n')
    assert main(["sweep", str(bad), "--workers", "1"]) == 2
    assert "sweep name" in capsys.readouterr().err
    assert not list(tmp_path.rglob("*escaped*")) and not list(tmp_path.rglob("rows.*"))


def test_damaged_results_lines_are_skipped_and_counted(tmp_path: Path) -> None:
    spec = make_spec("d", [(["paper-sim:0-2"], [0], [None])], SweepConfig(("astar",)))
    first = run_sweep(spec, tmp_path, workers=1)
    path = first.results_path
    lines = path.read_bytes().splitlines(keepends=True)
    fp = json.loads(lines[0])["fingerprint"]
    damaged = [b"\xff\xfe not utf-8\n", b"[" * 100000 + b"\n",
               json.dumps({"fingerprint": fp, "id": "paper-sim:1|seed=0|sun=default"}).encode() + b"\n",
               json.dumps({"fingerprint": fp, "id": "paper-sim:2|seed=0|sun=default", "rows": [{"x": 1}],
                           "paths": []}).encode() + b"\n"]
    path.write_bytes(lines[0] + b"".join(damaged))  # item 0 intact, items 1 and 2 damaged
    again = run_sweep(spec, tmp_path, workers=1)
    assert (again.reused, again.computed) == (1, 2)
    assert any(n.startswith("skipped 4 damaged line(s)") for n in again.notes)
    assert [r.identity() for r in again.rows] == [r.identity() for r in first.rows]


def test_cli_reports_damaged_lines_and_writes_clean_rows(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = write(tmp_path / "s.toml", 'algorithms = ["astar"]\nscenarios = ["paper-sim:0-1"]\n')
    assert main(["sweep", str(good), "--workers", "1", "--out", str(tmp_path / "o")]) == 0
    (results,) = (tmp_path / "o").glob("results-*.jsonl")
    with results.open("ab") as fh:
        fh.write(b'{"fingerprint": "' + json.loads(results.read_text().splitlines()[0])["fingerprint"].encode()
                 + b'", "id": "junk"}\n')
    capsys.readouterr()
    assert main(["sweep", str(good), "--workers", "1", "--out", str(tmp_path / "o")]) == 0
    assert "rover sweep: note: skipped 1 damaged line(s)" in capsys.readouterr().err
    csv_lines = (tmp_path / "o" / "rows.csv").read_text().splitlines()
    assert len(csv_lines) == 3 and all("paper-sim" in line for line in csv_lines[1:])


def test_a_second_sweep_into_the_same_folder_is_refused(tmp_path: Path) -> None:
    import fcntl

    from sim.experiments.sweep import results_path

    spec = make_spec("l", [(["paper-sim:0"], [0], [None])], SweepConfig(("astar",)))
    path = results_path(tmp_path, spec.config)
    with path.open("a") as fh:  # another sweep holds the file
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(InputError, match="another sweep is writing .*give another --out"):
            run_sweep(spec, tmp_path, workers=1)
    assert run_sweep(spec, tmp_path, workers=1).computed == 1  # the lock is gone with its holder
