"""``rover reproduce`` on one and on two workers (issue 12): the same files, workers started once,
results kept per item, the code fingerprinted, no simulator imported without simulation."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from planner.errors import InputError
from sim.experiments.reproduce import build_table, reproduce_spec, rows_json, table_markdown, write_report
from sim.experiments.sweep import (
    Item,
    SweepConfig,
    SweepOutcome,
    backends,
    finish_item,
    input_files,
    inputs_digest,
    item_entry,
    load_results,
    make_spec,
    results_line,
    run_sweep,
)
from sim.experiments.sweep import spec as sweep_spec

ROOT = Path(__file__).resolve().parents[1]
#: Fields that measure wall-clock time (they differ between any two runs).
TIMING = {"time_s", "wall_s"}


def untimed(x: Any) -> Any:
    """``x`` without the wall-clock fields, at any depth."""
    if isinstance(x, dict):
        return {k: untimed(v) for k, v in x.items() if k not in TIMING}
    if isinstance(x, list):
        return [untimed(v) for v in x]
    return x


def without_time_column(md: str) -> list[str]:
    lines = md.splitlines()
    col = lines[0].split(" | ").index("search time s")
    return [" | ".join(c for i, c in enumerate(line.split(" | ")) if i != col) for line in lines]


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[int, tuple[Path, SweepOutcome, dict, Any]]:
    """The reproduction on four environments and Mars at both suns, with one and with two workers."""
    out: dict[int, tuple[Path, SweepOutcome, dict, Any]] = {}
    for workers in (1, 2):
        d = tmp_path_factory.mktemp(f"w{workers}")
        spec = reproduce_spec(1, [0, 8, 37, 79], simulate=False)
        outcome = run_sweep(spec, d, workers=workers)
        out[workers] = (d, outcome, write_report(outcome, spec, d, command="test", make_figures=False), spec)
    return out


def test_one_and_two_workers_write_the_same_reproduction(runs: dict) -> None:
    (d1, o1, doc1, spec), (d2, o2, doc2, _) = runs[1], runs[2]
    assert o1.computed == o2.computed == 6
    assert [r.identity() for r in o1.rows] == [r.identity() for r in o2.rows]
    assert untimed(json.loads((d1 / "rows.json").read_text())) == untimed(json.loads((d2 / "rows.json").read_text()))
    assert without_time_column((d1 / "table.md").read_text()) == without_time_column((d2 / "table.md").read_text())
    assert [c for c in doc1["claims"] if "search time" not in c["claim"]] == \
        [c for c in doc2["claims"] if "search time" not in c["claim"]]
    records = [sorted((untimed(r) for r in load_results(o.results_path, spec.config).values()),
                      key=lambda r: r["id"]) for o in (o1, o2)]
    assert records[0] == records[1] and len(records[0]) == 6


def test_rows_json_is_the_indented_dump_of_the_rows_and_items(runs: dict) -> None:
    for d, outcome, _, _ in runs.values():
        text = (d / "rows.json").read_text()
        doc = {"schema": "rover.rows/1", "rows": [dataclasses.asdict(r) for r in outcome.rows],
               "items": [item_entry(r) for r in outcome.records]}
        assert text == json.dumps(doc, indent=2) + "\n"
        assert set(outcome.item_json) == {r["id"] for r in outcome.records}  # encoded by the workers
        reused = SweepOutcome(outcome.rows, outcome.records, 0, len(outcome.records), outcome.results_path)
        assert rows_json(reused) == text  # records read back from the results file: encoded here
    empty = SweepOutcome((), (), 0, 0, Path("x"))
    assert json.loads(rows_json(empty)) == {"schema": "rover.rows/1", "rows": [], "items": []}


def test_the_table_is_the_table_of_the_csv(runs: dict) -> None:
    from sim.experiments.reproduce import read_rows_csv

    for d, outcome, _, _ in runs.values():
        rows = read_rows_csv(d / "rows.csv")
        assert rows == list(outcome.rows)
        assert (d / "table.md").read_text() == table_markdown(build_table(rows))


def test_results_line_is_the_record_with_its_fingerprint() -> None:
    cfg = SweepConfig(("astar",))
    fin = finish_item(Item("paper-sim:3", 0), cfg)
    assert results_line("abc", fin.encoded) == json.dumps({"fingerprint": "abc", **fin.record})
    with pytest.raises(ValueError):
        results_line("abc", "{}")


def test_workers_start_once_and_never_in_the_parent(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pids = tmp_path / "pids"
    pids.mkdir()
    real_finish = backends.finish_item
    warmed: list[int] = []
    real_warm = backends._warm_parent

    def finish(item: Item, config: SweepConfig) -> Any:  # inherited by the forked workers
        (pids / f"{os.getpid()}-{item.id.replace('|', '_').replace(':', '_')}").touch()
        return real_finish(item, config)

    monkeypatch.setattr(backends, "finish_item", finish)
    monkeypatch.setattr(backends, "_warm_parent", lambda items, config: warmed.append(1) or real_warm(items, config))
    spec = make_spec("once", [(["paper-sim:0-15"], [0, 1], [None])], SweepConfig(("astar", "astar-po")))
    out = run_sweep(spec, tmp_path / "out", workers=2)
    assert out.computed == 32 and warmed == [1]
    by_pid: dict[str, int] = {}
    for f in pids.iterdir():
        pid = f.name.split("-", 1)[0]
        by_pid[pid] = by_pid.get(pid, 0) + 1
    assert sum(by_pid.values()) == 32 and len(by_pid) <= 2 and str(os.getpid()) not in by_pid


@pytest.mark.parametrize("workers", [1, 2])
def test_every_finished_item_is_in_the_file_when_it_is_reported(workers: int, tmp_path: Path) -> None:
    spec = make_spec("flush", [(["paper-sim:20-27"], [0], [None])], SweepConfig(("astar",)))
    seen: list[int] = []

    def progress(done: int, total: int, item_id: str | None) -> None:
        if item_id is None:
            return
        path = next(tmp_path.glob("results-*.jsonl"))
        lines = path.read_text().splitlines()  # another reader sees every finished line, whole
        assert len(lines) == done and all(json.loads(line)["id"] for line in lines)
        seen.append(done)
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path, workers=workers, progress=progress)
    assert seen == [1, 2, 3, 4, 5]
    kept = load_results(next(tmp_path.glob("results-*.jsonl")), spec.config)
    assert len(kept) == 5
    again = run_sweep(spec, tmp_path, workers=workers)
    assert again.reused == 5 and again.computed == 3


def test_the_fingerprint_hashes_the_code(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    names = {f.relative_to(ROOT).as_posix() for f in input_files()}
    assert {"planner/plan.py", "sim/experiments/pipeline.py", "sim/experiments/sweep/store.py",
            "models/rover.xml"} <= names
    (tmp_path / "planner").mkdir()
    module = tmp_path / "planner" / "a.py"
    module.write_text("x = 1\n")
    monkeypatch.setattr(sweep_spec, "_ROOT", tmp_path)
    first = inputs_digest()
    assert inputs_digest() == first
    module.write_text("x = 22\n")
    assert inputs_digest() != first
    second = inputs_digest()
    (tmp_path / "planner" / "b.py").write_text("")  # a new file
    assert inputs_digest() not in (first, second)


def test_spec_checks_builtin_names_without_building_them(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import planner.scenarios as scenarios

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError(f"loaded {args}")

    monkeypatch.setattr(scenarios, "load_scenario", refuse)
    spec = make_spec("names", [(["paper-sim:0-79", "mars"], [0, 1], [None, 250.0])], SweepConfig(("astar",)))
    assert len(spec.items) == 81 * 2 * 2
    with pytest.raises(InputError, match=r"paper-sim index must lie in 0..79, got 80"):
        make_spec("names", [(["paper-sim:75-80"], [0], [None])], SweepConfig(("astar",)))
    with pytest.raises(AssertionError, match="loaded"):  # a file is loaded to be checked
        make_spec("names", [([str(tmp_path / "map.npz")], [0], [None])], SweepConfig(("astar",)))
    monkeypatch.undo()
    with pytest.raises(InputError, match="map.npz"):
        make_spec("names", [([str(tmp_path / "map.npz")], [0], [None])], SweepConfig(("astar",)))
    with pytest.raises(InputError, match="unknown scenario 'paper-sim:x'"):
        make_spec("names", [(["paper-sim:x"], [0], [None])], SweepConfig(("astar",)))


def test_reproduce_without_simulation_imports_no_simulator(tmp_path: Path) -> None:
    code = ("import sys\nfrom sim.cli import main\n"
            f"assert main(['reproduce', '--no-sim', '--environments', '0', '--no-mars', '--no-figures', "
            f"'--workers', '1', '--out', {str(tmp_path / 'o')!r}]) == 0\n"
            "print(sorted(m for m in ('mujoco', 'rerun', 'matplotlib', 'rich', 'sim.physics.episode') "
            "if m in sys.modules), file=sys.stderr)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                       env={**os.environ, "PYTHONPATH": str(ROOT)}, check=True)
    assert r.stderr.strip().splitlines()[-1] == "[]", r.stderr
