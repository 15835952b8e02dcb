"""The package as a user installs it: a wheel (``pip install .``, not editable) in a fresh virtual
environment, its ``rover`` commands run from an empty folder.

The wheel is built from a copy of the sources (so the checkout gets no ``build/``), without build
isolation when the environment's setuptools can build wheels, else with it (that needs an index);
the test is skipped, saying why, when neither works (offline without a wheel-capable setuptools).
The fresh environment takes its dependencies from this interpreter's site-packages through a
``.pth`` file (a path line: the editable install's finder in that folder is not run), and is
installed with ``--no-deps --no-index``: nothing is downloaded.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: What a wheel is built from.
SOURCES = ("planner", "sim", "models", "pyproject.toml", "README.md")


def test_every_package_is_listed_in_pyproject() -> None:
    """An installed (non-editable) package has only the packages that pyproject.toml lists."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {
        ".".join(d.relative_to(ROOT).parts)
        for top in ("planner", "sim")
        for d in [ROOT / top, *(ROOT / top).rglob("*")]
        if d.is_dir() and d.name != "__pycache__" and any(d.glob("*.py"))
    }
    assert found <= listed, f"packages missing from pyproject.toml: {sorted(found - listed)}"
    assert config["package-dir"]["sim.models"] == "models"
    assert (ROOT / "models" / "rover.xml").is_file()  # the model stays at the repository's top level


def test_rover_model_path_finds_the_checkout_model() -> None:
    import sim

    assert sim.rover_model_path() == ROOT / "models" / "rover.xml"


def _run(cmd: list[str], cwd: Path, timeout: float,
         env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, check=False, env=env)


def _build_wheel(src: Path, out: Path) -> Path:
    attempts = []
    for isolation in (["--no-build-isolation"], []):
        try:
            proc = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", *isolation, "-w", str(out), "."],
                        cwd=src, timeout=120)
        except subprocess.TimeoutExpired:
            attempts.append(f"pip wheel {' '.join(isolation)}: timed out")
            continue
        wheels = sorted(out.glob("rover_pareto-*.whl"))
        if proc.returncode == 0 and wheels:
            return wheels[-1]
        last = [line for line in (proc.stderr + proc.stdout).splitlines() if line.strip()][-1:]
        attempts.append(f"pip wheel {' '.join(isolation) or '(isolated)'}: {' '.join(last)}")
    pytest.skip("cannot build a wheel here: " + "; ".join(attempts))


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh virtual environment with the wheel installed; returns its ``bin`` folder."""
    if shutil.which("pip", path=str(Path(sys.executable).parent)) is None and _run(
            [sys.executable, "-m", "pip", "--version"], cwd=ROOT, timeout=60).returncode != 0:
        pytest.skip("pip is not available to build and install a wheel")
    base = tmp_path_factory.mktemp("install")
    src = base / "src"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=ignore)
        else:
            shutil.copy2(path, src / name)
    wheel = _build_wheel(src, base / "dist")

    env_dir = base / "venv"
    venv.EnvBuilder(with_pip=False, symlinks=os.name != "nt").create(env_dir)
    bindir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    env_python = bindir / ("python.exe" if os.name == "nt" else "python")
    purelib = Path(_run([str(env_python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                        cwd=base, timeout=60).stdout.strip())
    ours = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (purelib / "_rover_test_deps.pth").write_text("".join(f"{p}\n" for p in sorted(ours)))
    proc = _run([sys.executable, "-m", "pip", "--python", str(env_python), "install", "--no-deps", "--no-index",
                 str(wheel)], cwd=base, timeout=120)
    if proc.returncode != 0 and "no such option: --python" in proc.stderr:
        pytest.skip("this pip cannot install into another environment (--python needs pip >= 22.3)")
    assert proc.returncode == 0, proc.stderr
    return bindir


def _clean_env(home: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "RERUN")}
    env.update(HOME=str(home), XDG_CONFIG_HOME=str(home / "config"), XDG_DATA_HOME=str(home / "data"))
    return env


def test_installed_package_runs_from_an_empty_folder(installed: Path, tmp_path: Path) -> None:
    work = tmp_path / "empty"
    work.mkdir()
    env = _clean_env(tmp_path / "home")
    python = installed / ("python.exe" if os.name == "nt" else "python")
    where = _run([str(python), "-c", "import sim; print(sim.__file__); print(sim.rover_model_path())"],
                 cwd=work, timeout=60, env=env)
    assert where.returncode == 0, where.stderr
    module, model = where.stdout.split()
    assert Path(module).is_relative_to(installed.parent), f"imported {module}, not the installed package"
    assert Path(model).is_file() and Path(model).is_relative_to(installed.parent)

    rover = str(installed / "rover")
    run = _run([rover, "run", "paper-sim:0", "-a", "astar", "--max-paths", "1", "--jobs", "1"],
               cwd=work, timeout=180, env=env)
    assert run.returncode == 0, run.stderr
    logs = work / "logs"
    assert len(list(logs.glob("paper-sim-0_*.json"))) == 1 and len(list(logs.glob("paper-sim-0_*.rrd"))) == 1
    assert {p.name for p in work.iterdir()} == {"logs"}


def test_installed_package_plans_on_a_geotiff(installed: Path, tmp_path: Path) -> None:
    rasterio = pytest.importorskip("rasterio")
    import numpy as np
    from rasterio.transform import Affine

    work = tmp_path / "empty"
    work.mkdir()
    rows, cols = 12, 16
    elev = np.add.outer(np.linspace(0.0, 2.0, rows), np.sin(np.linspace(0.0, 3.0, cols))).astype(np.float32)
    with rasterio.open(work / "dem.tif", "w", driver="GTiff", width=cols, height=rows, count=1, dtype="float32",
                       crs="EPSG:32633", transform=Affine(1.0, 0.0, 500000.0, 0.0, -1.0, 4000000.0)) as dst:
        dst.write(elev, 1)
    (work / "site.toml").write_text('name = "site"\nstart = [0, 0]\ngoal = [11, 15]\ndem = "dem.tif"\n')
    proc = _run([str(installed / "rover"), "plan", "site.toml", "-a", "astar"], cwd=work, timeout=120,
                env=_clean_env(tmp_path / "home"))
    assert proc.returncode == 0, proc.stderr
    assert "astar" in proc.stdout
