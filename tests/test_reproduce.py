"""``rover reproduce``: the paper's rows exactly as published, computed rows from the CSV, claims, files."""

from __future__ import annotations

import dataclasses
import json
import os
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import pytest
from helpers import png_has_colour

from planner.errors import InputError
from sim.cli import main
from sim.experiments.paper_table import TABLE_1, paper_row
from sim.experiments.reproduce import (
    Stat,
    build_table,
    claims,
    parse_environments,
    read_rows_csv,
    report,
    reproduce_spec,
    table_markdown,
    write_report,
    write_rows_csv,
)
from sim.experiments.sweep import Row, run_sweep

#: Table 1 of the paper, typed in again from the PDF for this test.
PUBLISHED = {
    ("astar-norm", "Simulation"): ("A*", "31.1", "0.72", "n/a", "0.19"),
    ("astar-po", "Simulation"): ("A*-PO", "28.3", "0.65", "n/a", "0.28"),
    ("astar-norm", "Mars"): ("A*", "161.4", "0.45", "0.53", "1.21"),
    ("astar-po", "Mars"): ("A*-PO", "151.3", "0.39", "0.69", "1.42"),
}


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, object]:
    """Planner-only reproduction on three environments and Mars at both sun angles."""
    out = tmp_path_factory.mktemp("rep")
    spec = reproduce_spec(1, [0, 8, 37], simulate=False)
    outcome = run_sweep(spec, out, workers=1)
    doc = write_report(outcome, spec, out, command="test")
    return out, doc, outcome


def test_paper_table_is_the_published_one() -> None:
    assert len(TABLE_1) == 4
    for (alg, env), (label, *values) in PUBLISHED.items():
        row = paper_row(alg, env)
        assert row is not None and row.label == label
        assert [row.steps, row.mean_elevation, row.solar_incidence, row.time_s] == values
    assert paper_row("astar-po", "Mars").values == {"steps": 151.3, "mean_elevation": 0.39,
                                                    "solar_incidence": 0.69, "time_s": 1.42}


def test_table_carries_the_published_numbers_exactly(small: tuple) -> None:
    out, doc, _ = small
    md = (out / "table.md").read_text()
    for (alg, env), (label, f1, f2, f3, t) in PUBLISHED.items():
        assert f"| {label} | {env} | paper ({alg}) | {f1} | - | {f2} | {f3} | {t} |" in md
    paper = [t for t in doc["table"] if t["source"] == "paper"]
    assert [(t["paper"]["steps"], t["paper"]["time_s"]) for t in paper] == [
        ("31.1", "0.19"), ("28.3", "0.28"), ("161.4", "1.21"), ("151.3", "1.42")]


def test_computed_rows_come_from_the_csv(small: tuple) -> None:
    out, doc, outcome = small
    rows = read_rows_csv(out / "rows.csv")
    assert rows == list(outcome.rows)  # floats round-trip exactly
    assert (out / "table.md").read_text() == table_markdown(build_table(rows))
    # Change one value in the CSV: the table built from it follows.
    changed = [dataclasses.replace(r, steps=1000) if r.algorithm == "astar-po" and r.scenario == "paper-sim:0"
               else r for r in rows]
    write_rows_csv(changed, out / "changed.csv")
    t = next(x for x in build_table(read_rows_csv(out / "changed.csv"))
             if x.algorithm == "astar-po" and x.environment == "Simulation" and x.source != "paper")
    original = next(x for x in doc["table"] if x["algorithm"] == "astar-po" and x["environment"] == "Simulation"
                    and x["source"] != "paper")
    assert t.stat("steps").mean > original["stats"]["steps"]["mean"]


def test_table_groups_rows_and_counts(small: tuple) -> None:
    _, doc, _ = small
    envs = [(t["environment"], t["algorithm"], t["source"]) for t in doc["table"]]
    assert [e for e in envs if e[2] == "paper"] == [
        ("Simulation", "astar-norm", "paper"), ("Simulation", "astar-po", "paper"),
        ("Mars", "astar-norm", "paper"), ("Mars", "astar-po", "paper")]
    computed = {(t["environment"], t["algorithm"]): t for t in doc["table"] if t["source"] != "paper"}
    assert computed[("Simulation", "astar")]["n"] == 3 and computed[("Mars", "astar-po")]["n"] == 2
    assert computed[("Mars, sun 70°", "pareto")]["front_size"]["mean"] >= 1
    assert {e for e, _ in computed} == {"Simulation", "Mars", "Mars, sun 70°", "Mars, sun 250°"}


def test_outputs_and_figures_are_written(small: tuple) -> None:
    out, doc, _ = small
    for name in ("rows.csv", "rows.json", "table.md", "table.csv", "claims.md", "reproduce.json",
                 "paths_paper_sim.png", "paths_mars.png", "fronts.png"):
        assert (out / name).is_file(), name
    assert (out / "paths_mars.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = json.loads((out / "rows.json").read_text())["rows"]
    assert len(rows) == 5 * 4  # (3 environments + 2 Mars suns) x 4 algorithms
    assert json.loads((out / "reproduce.json").read_text())["schema"] == "rover.reproduce/1"


def _row(item: str, alg: str, steps: int, elev: float, scenario: str = "paper-sim:0") -> Row:
    fields = {f.name: None for f in dataclasses.fields(Row)}
    fields.update(item_id=item, scenario=scenario, seed=0, algorithm=alg, found=True, steps=steps,
                  mean_elevation=elev, expansions=1, time_s=0.01)
    return Row(**fields)


def test_claim_verdicts_follow_the_numbers() -> None:
    rows = [_row("a", "astar-norm", 30, 0.5), _row("a", "astar-po", 28, 0.6),
            _row("b", "astar-norm", 30, 0.5), _row("b", "astar-po", 29, 0.6)]
    found = {c.claim: c for c in claims(rows)}
    shorter = found["Simulation: A*-PO's paths are shorter than A*'s (F1)"]
    assert shorter.holds is True and "better in 2, equal in 0, worse in 0 of 2" in shorter.here
    assert found["Simulation: A*-PO's paths lie lower than A*'s (F2)"].holds is False


def test_stat_and_environment_lists() -> None:
    s = Stat.of([1.0, None, 3.0])
    assert (s.mean, s.n) == (2.0, 2) and s.format(".1f") == "2.0 ± 1.4"
    assert Stat.of([]).format() == "-"
    assert parse_environments("0-3,10") == [0, 1, 2, 3, 10]
    assert parse_environments("0-79/10") == [0, 10, 20, 30, 40, 50, 60, 70]
    with pytest.raises(InputError):
        parse_environments("x")
    with pytest.raises(InputError):
        reproduce_spec(0)


def test_cli_reproduce_no_sim_and_bad_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    assert main(["reproduce", "--no-sim", "--environments", "0-1", "--no-mars", "--no-figures",
                 "--workers", "1", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| A*-PO | Simulation | paper (astar-po) | 28.3 |" in text and "| claim |" in text
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["reproduce", "--no-sim", "--environments", "0", "--out", str(blocker / "x")]) == 2
    assert main(["reproduce", "--no-sim", "--environments", "0", "--runs", "0"]) == 2
    assert main(["reproduce", "--no-sim", "--environments", "0", "--backend", "local", "--address", "x:1",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("rover reproduce: error: ") for line in err)


def _failing_figure(records: list, path: Path) -> Path:
    raise ValueError(f"cannot draw {path.name}")


def _dying_figure(records: list, path: Path) -> Path:
    os._exit(3)


def test_figures_drawn_by_two_processes_are_the_same_files(small: tuple, tmp_path: Path,
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """Two forked processes draw the figures (``workers >= 2``) into the same bytes as one, in the
    order of ``reproduce.json``; a figure that fails in a process fails the call with its error."""
    out, doc, outcome = small
    made = report.figures(outcome.records, tmp_path, workers=2)
    assert [p.name for p in made] == [Path(p).name for p in doc["files"]["figures"]]
    for p in made:
        assert p.read_bytes() == (out / p.name).read_bytes(), p.name
    monkeypatch.setattr(report, "FIGURES", (*report.FIGURES[:2], ("fronts.png", _failing_figure)))
    with pytest.raises(ValueError, match="cannot draw fronts.png"):
        report.figures(outcome.records, tmp_path, workers=2)
    monkeypatch.setattr(report, "FIGURES", (*report.FIGURES[:2], ("fronts.png", _dying_figure)))
    with pytest.raises(BrokenProcessPool):  # a figure process that dies names no figure
        report.figures(outcome.records, tmp_path, workers=2)


def test_a_report_whose_figures_fail_keeps_its_document(small: tuple, tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """``reproduce.json`` is written before the figures: when drawing fails (or is interrupted) it
    holds the whole table and says the figures are missing; once they are drawn, the note is gone."""
    _, doc, outcome = small
    spec = reproduce_spec(1, [0, 8, 37], simulate=False)
    monkeypatch.setattr(report, "FIGURES", (*report.FIGURES[:2], ("fronts.png", _failing_figure)))
    with pytest.raises(ValueError, match="cannot draw fronts.png"):
        write_report(outcome, spec, tmp_path, command="test")
    kept = json.loads((tmp_path / "reproduce.json").read_text())
    assert kept["notes"] == [*doc["notes"], report.FIGURES_PENDING] and kept["files"]["figures"] == []
    assert kept["table"] == doc["table"] and kept["claims"] == doc["claims"]
    assert report.FIGURES_PENDING not in doc["notes"] and len(doc["files"]["figures"]) == 3


def test_fronts_figure_draws_simulated_points(small: tuple, tmp_path: Path) -> None:
    from sim.experiments.reproduce import figure_fronts

    _, _, outcome = small
    records = json.loads(json.dumps(outcome.records))
    for rec in records:
        for p in rec["paths"]:
            q = p["planned"]
            p["simulated"] = {"outcome": "reached", "distance_m": q["length_m"] * 1.01,
                              "electrical_energy_j": q["energy_j"] * 1.2,
                              "solar_incidence_distance": q["solar_incidence"]}
    assert figure_fronts(records, tmp_path / "f.png") == tmp_path / "f.png"
    from matplotlib.colors import to_rgb

    assert png_has_colour(tmp_path / "f.png", to_rgb("tab:orange"))  # the simulated points were drawn
    for rec in records:  # nothing simulated: planned points only
        for p in rec["paths"]:
            p["simulated"] = None
    figure_fronts(records, tmp_path / "g.png")
    assert png_has_colour(tmp_path / "g.png", to_rgb("tab:blue"))
    assert not png_has_colour(tmp_path / "g.png", to_rgb("tab:orange"))


@pytest.mark.parametrize("index", range(len(report.FIGURES)))
def test_every_title_and_label_of_a_figure_is_inside_it(small: tuple, tmp_path: Path, index: int,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.pyplot as plt

    _, _, outcome = small
    kept = []
    monkeypatch.setattr(plt, "close", kept.append)  # keep the figure the function would close
    name, draw = report.FIGURES[index]
    assert draw(outcome.records, tmp_path / name) == tmp_path / name
    (fig,) = kept
    fig.canvas.draw()  # the axis labels are placed in pixels when drawn: at this dpi
    renderer = fig.canvas.get_renderer()
    box = fig.bbox
    texts = [fig._suptitle] + [t for ax in fig.axes for t in (ax.title, ax.xaxis.label, ax.yaxis.label)]
    for t in texts:
        if t is None or not t.get_text():
            continue
        e = t.get_window_extent(renderer)
        assert box.x0 - 0.5 <= e.x0 and e.x1 <= box.x1 + 0.5 and box.y0 - 0.5 <= e.y0 and e.y1 <= box.y1 + 0.5, \
            f"{name}: {t.get_text()!r} is cut at the figure's edge ({e} outside {box})"
    plt.close(fig)
