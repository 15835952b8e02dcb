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


def test_planner_never_imports_sim_mujoco_or_rerun() -> None:
    for path in (ROOT / "planner").glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for name in names:
                assert name.split(".")[0] not in {"sim", "mujoco", "rerun"}, f"{path.name}: {name}"


def test_library_code_never_prints() -> None:
    for pkg in ("planner", "sim"):
        for path in (ROOT / pkg).glob("*.py"):
            if path.name.startswith("cmd_") or path.name == "cli.py":
                continue
            tree = ast.parse(path.read_text())
            for node in ast.walk(tree):
                if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "print":
                    raise AssertionError(f"{pkg}/{path.name} calls print() at line {node.lineno}")


def test_logs_folder_kept_but_ignored() -> None:
    assert (ROOT / "logs" / ".gitkeep").exists()
    ignore = (ROOT / ".gitignore").read_text().splitlines()
    assert "logs/*" in ignore and "!logs/.gitkeep" in ignore


def test_run_stem_names_scenario_seed_and_time() -> None:
    from sim.experiments.runfiles import run_stem

    stem = run_stem("paper-sim:3", 7, when=1765603381.25)
    assert stem == "paper-sim-3_seed7_20251213T052301-250"
    assert run_stem("maps/crater.npz", 0, when=0.0).startswith("crater_seed0_19700101T000000")
    assert "." not in stem  # Path.with_suffix must not eat part of the timestamp
