"""rover-pareto simulator side: physics, the ground-truth world, recordings, experiments, the CLI.

Sub-packages, imported one way (``cli`` -> ``experiments`` -> ``recording``, ``physics`` ->
``planner``): ``physics`` (MuJoCo scene, controller, meters, episode), ``world`` (the ground truth
the rover drives and senses), ``recording`` (rerun files), ``experiments`` (the run pipeline,
comparisons, sweeps, the paper's table) and ``cli`` (one module per ``rover`` command). The planner
never imports this package.
"""

from pathlib import Path

from planner.jit_cache import install as _install_cache_stamps

_install_cache_stamps(Path(__file__).parent, ("planner", "sim"))  # before any kernel is decorated

#: Repository root when running from a source checkout (``models/`` and ``logs/`` beside ``sim/``).
PROJECT_ROOT = Path(__file__).resolve().parent.parent

#: File name of the rover's MJCF model, in ``models/`` of a checkout or ``sim/models/`` of a wheel.
ROVER_MODEL_FILE = "rover.xml"


def rover_model_path() -> Path:
    """The rover's MJCF model: ``models/rover.xml`` of the source checkout, else the copy the
    package ships (``sim/models/rover.xml`` in an installed wheel: ``pyproject.toml`` maps the
    repository's top-level ``models/`` to the data package ``sim.models``).

    Returns the checkout's path when neither exists, so that the error names the file to restore.
    """
    checkout = PROJECT_ROOT / "models" / ROVER_MODEL_FILE
    if checkout.is_file():
        return checkout
    packaged = Path(__file__).resolve().parent / "models" / ROVER_MODEL_FILE
    if packaged.is_file():
        return packaged
    try:  # an editable install that maps sim.models elsewhere
        from importlib import resources

        found = resources.files("sim.models") / ROVER_MODEL_FILE
        if found.is_file():
            return Path(str(found))
    except (ModuleNotFoundError, TypeError, OSError):
        pass
    return checkout


#: Folder of the rover model (see :func:`rover_model_path`).
MODELS_DIR = rover_model_path().parent


def default_log_dir() -> Path:
    """Where outputs go by default: the checkout's ``logs/`` when running from a source checkout
    (it has ``pyproject.toml`` and ``logs/.gitkeep``), else ``./logs`` under the current folder
    (an installed package has no repository to write into)."""
    if (PROJECT_ROOT / "pyproject.toml").is_file() and (PROJECT_ROOT / "logs" / ".gitkeep").is_file():
        return PROJECT_ROOT / "logs"
    return Path.cwd() / "logs"
