"""rover-pareto simulator side: physics, the ground-truth world, recordings, experiments, the CLI.

Sub-packages, imported one way (``cli`` -> ``experiments`` -> ``recording``, ``physics`` ->
``planner``): ``physics`` (MuJoCo scene, controller, meters, episode), ``world`` (the ground truth
the rover drives and senses), ``recording`` (rerun files), ``experiments`` (the run pipeline,
comparisons, sweeps, the paper's table) and ``cli`` (one module per ``rover`` command). The planner
never imports this package.
"""

from pathlib import Path

#: Repository root when running from a source checkout (``models/`` and ``logs/`` beside ``sim/``).
PROJECT_ROOT = Path(__file__).resolve().parent.parent
MODELS_DIR = PROJECT_ROOT / "models"


def default_log_dir() -> Path:
    """Where outputs go by default: the checkout's ``logs/`` when running from a source checkout
    (it has ``pyproject.toml`` and ``logs/.gitkeep``), else ``./logs`` under the current folder
    (an installed package has no repository to write into)."""
    if (PROJECT_ROOT / "pyproject.toml").is_file() and (PROJECT_ROOT / "logs" / ".gitkeep").is_file():
        return PROJECT_ROOT / "logs"
    return Path.cwd() / "logs"
