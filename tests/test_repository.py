"""Repository rules: the README's set-up commands, CI running the same test command, layering."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```bash\n(.+?)\n```", text)[:2]


def test_readme_opens_with_the_two_setup_commands() -> None:
    main_job, tests = readme_commands()
    assert main_job.endswith("rover run")
    assert tests.endswith("python -m pytest -q")
    assert main_job.split("&&")[:2] == tests.split("&&")[:2]  # same fresh-venv install


def test_ci_runs_exactly_the_readme_test_command() -> None:
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert readme_commands()[1] in ci


def _imports(path: Path) -> list[tuple[int, str]]:
    """``(line, module)`` of every import in a file (``from a import b`` also gives ``a.b``)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.append((node.lineno, node.module))
            out += [(node.lineno, f"{node.module}.{a.name}") for a in node.names]  # "from sim import episode"
    return out


def _modules(folder: str) -> list[Path]:
    return sorted((ROOT / folder).rglob("*.py"))


def test_planner_never_imports_sim_mujoco_or_rerun() -> None:
    for path in _modules("planner"):
        for line, name in _imports(path):
            assert name.split(".")[0] not in {"sim", "mujoco", "rerun"}, f"{path}:{line}: {name}"


#: What each sub-package of sim/ may import from sim/ (imports run one way:
#: cli -> experiments -> recording, physics, world -> planner).
LAYERS = {
    "world": {"world"},
    "physics": {"physics", "world"},
    "recording": {"recording", "physics", "world"},
    "experiments": {"experiments", "recording", "physics", "world"},
    "cli": {"cli", "experiments", "recording", "physics", "world"},
}


def test_sim_imports_run_one_way() -> None:
    for path in _modules("sim"):
        parts = path.relative_to(ROOT / "sim").parts
        if len(parts) == 1:
            continue  # sim/__init__.py: paths only
        layer = parts[0]
        assert layer in LAYERS, f"sim/{layer}/ is not a known layer: add it to LAYERS"
        for line, name in _imports(path):
            bits = name.split(".")
            if bits[0] != "sim" or len(bits) < 2 or bits[1] not in LAYERS:
                continue
            assert bits[1] in LAYERS[layer], f"{path.relative_to(ROOT)}:{line} imports {name}"


def test_no_command_module_imports_another() -> None:
    commands = {p.stem for p in (ROOT / "sim" / "cli").glob("*.py")} - {"__init__", "__main__", "common"}
    for path in (ROOT / "sim" / "cli").glob("*.py"):
        for line, name in _imports(path):
            bits = name.split(".")
            if bits[:2] == ["sim", "cli"] and len(bits) > 2 and bits[2] in commands and bits[2] != path.stem:
                raise AssertionError(f"sim/cli/{path.name}:{line} imports the command module {name}")


def test_modules_are_small_and_sim_top_level_is_a_handful() -> None:
    for path in [*_modules("planner"), *_modules("sim")]:
        lines = len(path.read_text().splitlines())
        assert lines <= 450, f"{path.relative_to(ROOT)} has {lines} lines (at most 450)"
    top = [p.name for p in (ROOT / "sim").iterdir() if p.suffix == ".py"]
    assert top == ["__init__.py"], top


def test_library_code_never_prints() -> None:
    for path in [*_modules("planner"), *_modules("sim")]:
        if path.relative_to(ROOT).parts[:2] == ("sim", "cli"):
            continue  # the command line prints
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "print":
                raise AssertionError(f"{path.relative_to(ROOT)} calls print() at line {node.lineno}")


def test_sweep_fingerprint_covers_every_module_an_item_runs() -> None:
    # after a move, changed code must not silently reuse old results: every module of planner/ and
    # sim/ that a sweep item imports (the pipeline with simulation) is hashed into the fingerprint
    import subprocess
    import sys

    code = ("import sys, sim.experiments.sweep.store, sim.experiments.pipeline, sim.physics.episode\n"
            "for n, m in sorted(sys.modules.items()):\n"
            "    if n.split('.')[0] in ('planner', 'sim') and getattr(m, '__file__', None):\n"
            "        print(m.__file__)\n")
    files = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    from sim.experiments.sweep.spec import INPUT_FILES

    covered = {f.resolve() for pattern in INPUT_FILES for f in ROOT.glob(pattern)}
    outside = ("sim/cli/", "sim/recording/", "sim/__init__.py")  # what an item's numbers do not depend on
    missing = [f for f in (str(Path(p).resolve().relative_to(ROOT)) for p in files)
               if not f.startswith(outside) and (ROOT / f).resolve() not in covered]
    assert len(files) > 20 and not missing, f"not in INPUT_FILES: {missing}"


def test_every_benchmark_imports() -> None:
    # a benchmark that no longer imports (a planner name it used was removed) fails here, not in a
    # reader's hands: import each one (their work runs under ``main()`` only)
    import subprocess
    import sys

    names = sorted(p.stem for p in (ROOT / "benchmarks").glob("*.py") if p.stem != "__init__")
    code = "import importlib, sys\nfor n in sys.argv[1:]:\n    importlib.import_module('benchmarks.' + n)\n"
    proc = subprocess.run([sys.executable, "-c", code, *names], capture_output=True, text=True, cwd=ROOT)
    assert len(names) > 15 and proc.returncode == 0, proc.stderr[-2000:]


def test_logs_folder_kept_but_ignored() -> None:
    assert (ROOT / "logs" / ".gitkeep").exists()
    ignore = (ROOT / ".gitignore").read_text().splitlines()
    assert "logs/*" in ignore and "!logs/.gitkeep" in ignore


def test_run_stem_names_scenario_seed_and_time() -> None:
    from sim.recording.runfiles import run_stem

    stem = run_stem("paper-sim:3", 7, when=1765603381.25)
    assert stem == "paper-sim-3_seed7_20251213T052301-250"
    assert run_stem("maps/crater.npz", 0, when=0.0).startswith("crater_seed0_19700101T000000")
    assert "." not in stem  # Path.with_suffix must not eat part of the timestamp
