"""``rover run`` writes a complete rerun recording beside its JSON: normal, failed and interrupted runs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import interrupt_episode_on_call
from test_recording import column_values, read_chunks, temporal_rows

from sim import cli
from sim.recording.rrdfile import verify_rrd


@pytest.fixture(autouse=True)
def _home(tmp_home) -> None:  # noqa: ANN001
    """rerun's CLI writes analytics under HOME: keep them in the temporary folder."""


@pytest.fixture
def corridor_map(tmp_path: Path) -> Path:
    occ = np.zeros((5, 7), dtype=bool)
    occ[2, 1:6] = True
    elev = np.linspace(0.0, 0.3, 35).reshape(5, 7)
    path = tmp_path / "corridor.npz"
    np.savez(path, occupancy=occ, elevation=elev, start=np.array([0, 0]), goal=np.array([4, 6]))
    return path


def test_run_writes_a_verified_recording(corridor_map: Path, tmp_path: Path, capsys) -> None:  # noqa: ANN001
    logs = tmp_path / "logs"
    code = cli.main(["run", str(corridor_map), "-a", "astar", "--json", "--log-dir", str(logs),
                     "--sun-azimuth", "250", "--jobs", "1"])
    out = capsys.readouterr()
    assert code == 0, out.err
    doc = json.loads(out.out)
    rrd = Path(doc["recording"])
    assert rrd.parent == logs and rrd.suffix == ".rrd" and rrd.stem == Path(doc["log_json"]).stem
    assert f"open it with: rerun {rrd}" in out.err
    assert verify_rrd(rrd) is None
    (episode,) = doc["episodes"]
    assert episode["recording"] == str(rrd)
    chunks = read_chunks(rrd)
    energy = column_values(chunks["plots/mechanical_energy/astar-0"], "Scalars:scalars")
    assert energy[-1] == pytest.approx(episode["simulated"]["energy_j"], rel=1e-9)
    rows = temporal_rows(chunks["world/rover/astar-0"])
    assert rows > 10 and temporal_rows(chunks["plots/mechanical_energy/astar-0"]) == rows
    h, w = 5, 7
    assert len(column_values(chunks["world/terrain"], "Mesh3D:vertex_positions")) == h * w
    assert column_values(chunks["__properties/status"], "status") == ["complete"]


def test_interrupted_run_keeps_a_verified_recording(corridor_map: Path, tmp_path: Path, capsys,
                                                     monkeypatch) -> None:  # noqa: ANN001
    interrupt_episode_on_call(monkeypatch, 2)
    logs = tmp_path / "logs"
    code = cli.main(["run", str(corridor_map), "-a", "astar", "-a", "astar-po-matlab",
                     "--corner-cutting", "--log-dir", str(logs), "--jobs", "1"])
    err = capsys.readouterr().err
    assert code == 130
    assert "interrupted after 1 episode(s)" in err
    (rrd,) = logs.glob("*.rrd")
    assert verify_rrd(rrd) is None
    doc = json.loads(next(logs.glob("*.json")).read_text())
    assert doc["complete"] is False and len(doc["episodes"]) == 1
    chunks = read_chunks(rrd)
    assert column_values(chunks["__properties/status"], "status") == ["interrupted"]
    assert "plots/mechanical_energy/astar-0" in chunks


def test_rerun_off_is_refused_and_no_log_writes_no_rrd(corridor_map: Path, tmp_path: Path, capsys,
                                                      monkeypatch) -> None:  # noqa: ANN001
    monkeypatch.setenv("RERUN", "off")
    code = cli.main(["run", str(corridor_map), "-a", "astar", "--log-dir", str(tmp_path / "a")])
    err = capsys.readouterr().err
    assert code == 2 and "RERUN" in err and len(err.strip().splitlines()) == 1
    code = cli.main(["run", str(corridor_map), "-a", "astar", "--no-log", "--log-dir", str(tmp_path / "b"),
                     "--jobs", "1"])
    assert code == 0
    assert not list((tmp_path / "b").glob("*.rrd")) and list((tmp_path / "b").glob("*.json"))
