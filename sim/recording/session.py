"""Rerun recording of a run: one ``.rrd`` file per ``rover run``, to open in the rerun viewer.

A :class:`RunRecording` writes, in this order:

* recording properties (``scenario``: name, seed, grid, sun, algorithms; ``software``: package,
  MuJoCo, rerun and Python versions; ``status`` at close) and a default blueprint (the 3D view
  beside the plots, text summary, time panel on ``sim_time``);
* static geometry (:meth:`RunRecording.log_plans`): ``world`` (RIGHT_HAND_Z_UP, metres),
  ``world/terrain`` (a mesh with one vertex per cell centre, coloured by elevation),
  ``world/obstacles`` (one box per rock cell), ``world/plan/<algorithm>/<k>`` (one line per
  planned path, one colour per algorithm) and ``world/sun`` (an arrow towards the sun);
* per episode (:meth:`RunRecording.log_episode`), over the ``sim_time`` duration timeline:
  ``world/rover/<episode>`` (Transform3D; static ``body``, ``panel`` and ``wheels`` shapes under
  it), ``world/trajectory/<episode>`` (the driven path), ``events`` (the outcome, at the last
  step) and ``plots/<quantity>/<episode>[/<series>]`` for ``power``, ``energy`` (``simulated``,
  ``electrical`` and ``planned``), ``incidence`` (``simulated`` and ``planned``), ``speed`` and
  ``cross_track``. Episodes are named ``<algorithm>-<k>`` and all start at ``sim_time`` 0, so
  the rovers of a run drive side by side in the viewer;
* ``summary`` (:meth:`RunRecording.log_summary`): a markdown table.

Time series are written with ``send_columns`` (one call per series, not one per step). Positions
are in the planner's world frame (see :mod:`planner.grid`): East-North-Up metres, cell
``(r, c)`` centred at ``x = (c + 0.5) s, y = (r + 0.5) s``.

The file is complete (it has its footer and passes ``rerun rrd verify``) once
:meth:`RunRecording.close` has run; call it in ``finally`` (or use the recording as a context
manager) so that a failed or interrupted run keeps what was simulated so far. A recording made
with ``path=None`` (``--no-log``) never imports rerun and every method is a no-op.

``RERUN=off`` (or ``0``/``false``) in the environment makes the rerun SDK drop everything
silently; :func:`check_rerun_enabled` turns that into an :class:`~planner.errors.InputError`.
"""

from __future__ import annotations

import logging
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import uuid
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.errors import InputError
from planner.grid import cell_to_world
from sim.experiments.runfiles import ensure_log_dir

if TYPE_CHECKING:
    import rerun as rr

    from planner.plan import PlanResult
    from planner.rover import RoverParams
    from planner.scenarios import Scenario
    from sim.physics.trace import EpisodeTrace

log = logging.getLogger(__name__)

#: The timeline of every time series (a duration, seconds since the episode start).
TIMELINE = "sim_time"

#: Values of the ``RERUN`` environment variable that make the SDK drop all logging.
RERUN_OFF_VALUES = ("off", "0", "false")

#: Height of the rock boxes drawn on obstacle cells, as a fraction of the cell size.
ROCK_HEIGHT_FRACTION = 0.3

#: Height of the planned paths above the terrain, metres (keeps them visible over the mesh).
PLAN_LIFT_M = 0.05

#: Colours (RGB) given to the algorithms in the order of the run's algorithm list.
PALETTE: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
)

#: Stops of the elevation colour ramp (low to high): deep basalt to pale dust.
_ELEVATION_STOPS = np.array(
    [[40, 30, 60], [110, 50, 40], [180, 90, 50], [220, 160, 100], [250, 235, 200]], dtype=float
)

#: ``(quantity, series key in EpisodeTrace.series, sub-entity or "" , label)``.
_SERIES: tuple[tuple[str, str, str, str], ...] = (
    ("power", "wheel_power_w", "", "wheel power (W)"),
    ("energy", "energy_j", "simulated", "energy, simulated (J)"),
    ("energy", "electrical_energy_j", "electrical", "energy, electrical (J)"),
    ("energy", "planned_energy_j", "planned", "energy, planned (J)"),
    ("incidence", "incidence", "simulated", "incidence, simulated"),
    ("incidence", "planned_incidence", "planned", "incidence, planned"),
    ("speed", "speed_mps", "", "speed (m/s)"),
    ("cross_track", "cross_track_m", "", "cross-track error (m)"),
)

#: Most points kept in a driven-trajectory line (longer episodes are subsampled for the line only).
_TRAJECTORY_MAX_POINTS = 5000


def recording_path(log_dir: Path, stem: str) -> Path:
    """Path of a run's recording: ``<log_dir>/<stem>.rrd``, the folder created and checked.

    Parameters
    ----------
    log_dir
        The log folder (``--log-dir``, default :data:`sim.LOGS_DIR`).
    stem
        The run's file stem (:func:`sim.experiments.runfiles.run_stem`).

    Raises
    ------
    InputError
        If the folder cannot be created or is not writable.
    """
    return ensure_log_dir(Path(log_dir)) / f"{stem}.rrd"


def check_rerun_enabled() -> None:
    """Raise ``InputError`` when the environment would make rerun drop the recording silently.

    The rerun SDK reads ``RERUN`` (``on``/``off``, also ``1``/``0``, ``true``/``false``, any case)
    and, when it is off, turns every logging call into a no-op and writes no file.

    Raises
    ------
    InputError
        If ``RERUN`` is set to a value that disables logging.
    """
    value = os.environ.get("RERUN")
    if value is not None and value.strip().lower() in RERUN_OFF_VALUES:
        raise InputError(
            f"RERUN={value} in the environment disables rerun logging, so no recording would be "
            "written: unset it, or pass --no-log to run without a recording"
        )


def episode_name(trace: EpisodeTrace) -> str:
    """Entity name of an episode: ``<algorithm>-<k>`` with ``k`` the path index."""
    return f"{trace.algorithm}-{trace.path_index}"


def elevation_colors(elevation_norm: np.ndarray) -> np.ndarray:
    """RGB ``uint8`` colours of normalised elevations in [0, 1] (a dark-to-pale ramp).

    Parameters
    ----------
    elevation_norm
        Array of any shape with values in [0, 1] (clipped).

    Returns
    -------
    numpy.ndarray
        ``uint8`` array of shape ``elevation_norm.shape + (3,)``.
    """
    e = np.clip(np.asarray(elevation_norm, dtype=float), 0.0, 1.0)
    pos = e * (len(_ELEVATION_STOPS) - 1)
    lo = np.minimum(np.floor(pos).astype(np.int64), len(_ELEVATION_STOPS) - 2)
    frac = (pos - lo)[..., None]
    rgb = _ELEVATION_STOPS[lo] * (1.0 - frac) + _ELEVATION_STOPS[lo + 1] * frac
    return np.round(rgb).astype(np.uint8)


def terrain_mesh(
    elevation_m: np.ndarray, elevation_norm: np.ndarray, cell_size_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Triangle mesh of a terrain grid with one vertex per cell centre.

    Parameters
    ----------
    elevation_m
        ``(H, W)`` heights of the cell centres, metres.
    elevation_norm
        ``(H, W)`` heights normalised to [0, 1] (for the colours).
    cell_size_m
        Cell edge length, metres.

    Returns
    -------
    vertices, triangles, colors
        ``(H*W, 3)`` float32 positions (vertex ``r*W + c`` is cell ``(r, c)``), ``(2*(H-1)*(W-1),
        3)`` uint32 counter-clockwise (upward-facing) triangles and ``(H*W, 3)`` uint8 colours.
    """
    elevation_m = np.asarray(elevation_m, dtype=float)
    h, w = elevation_m.shape
    rows, cols = np.mgrid[0:h, 0:w]
    xy = cell_to_world(np.stack([rows, cols], axis=-1).reshape(-1, 2), cell_size_m)
    vertices = np.column_stack([xy, elevation_m.reshape(-1)]).astype(np.float32)
    idx = np.arange(h * w, dtype=np.uint32).reshape(h, w)
    a = idx[:-1, :-1].ravel()  # (r, c)
    b = idx[:-1, 1:].ravel()  # (r, c+1): +x
    c = idx[1:, :-1].ravel()  # (r+1, c): +y
    d = idx[1:, 1:].ravel()
    triangles = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    colors = elevation_colors(np.asarray(elevation_norm).reshape(-1))
    return vertices, triangles, colors


def _package_version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"


def rerun_cli_command() -> list[str]:
    """Command that runs the rerun CLI of the installed rerun-sdk (the venv's first)."""
    exe = shutil.which("rerun", path=str(Path(sys.executable).parent))
    if exe is not None:
        return [exe]
    return [sys.executable, "-m", "rerun_cli"]


def verify_rrd(path: Path | str, timeout_s: float = 120.0) -> str | None:
    """Check a recording with ``rerun rrd verify`` (footer included).

    ``rerun rrd verify`` exits 0 on a file it cannot decode at all (it reports "0 files verified"),
    so the count in its report is checked too.

    Parameters
    ----------
    path
        The ``.rrd`` file.
    timeout_s
        Give up after this many seconds.

    Returns
    -------
    str or None
        ``None`` when the file verifies, else the reason (the CLI's last lines).
    """
    path = Path(path)
    if not path.is_file():
        return f"{path} does not exist"
    try:
        proc = subprocess.run(
            [*rerun_cli_command(), "rrd", "verify", str(path)],
            capture_output=True, text=True, timeout=timeout_s, check=False,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"rerun rrd verify could not run: {exc}"
    report = (proc.stderr + proc.stdout).strip()
    m = re.search(r"(\d+) files? verified without error", report)
    if proc.returncode == 0 and m is not None and int(m.group(1)) == 1:
        return None
    tail = " | ".join(line.strip() for line in report.splitlines()[-3:] if line.strip())
    return f"rerun rrd verify failed (exit {proc.returncode}): {tail or 'no output'}"


def _rgb(algorithm: str, algorithms: Sequence[str]) -> tuple[int, int, int]:
    try:
        i = list(algorithms).index(algorithm)
    except ValueError:
        i = len(algorithms) + sum(algorithm.encode())  # stable colour for an unlisted name
    return PALETTE[i % len(PALETTE)]


def _lighter(rgb: tuple[int, int, int], amount: float = 0.5) -> tuple[int, int, int]:
    r, g, b = (int(round(v + (255 - v) * amount)) for v in rgb)
    return (r, g, b)


class RunRecording:
    """The rerun recording of one run, written to one ``.rrd`` file.

    Use it as a context manager, or call :meth:`close` in ``finally``: the file is complete only
    after :meth:`close`, and it is then complete however the run ended.

    Parameters
    ----------
    path
        The ``.rrd`` file to write (see :func:`recording_path`); ``None`` disables the recording
        (``--no-log``): nothing is imported and every method is a no-op.
    scenario
        The run's scenario (its name, seed, grid and sun go into the recording properties).
    algorithms
        The run's algorithms, in order (they fix the colours).
    application_id
        The rerun application id (the viewer groups recordings by it).

    Raises
    ------
    InputError
        If ``RERUN=off`` would drop the recording, or the file's folder is not writable.

    Examples
    --------
    >>> with RunRecording(path, scenario=sc, algorithms=["astar", "pareto"]) as rec:  # doctest: +SKIP
    ...     rec.log_plans(results)
    ...     for i, trace in enumerate(traces):
    ...         rec.log_episode(i, trace)
    ...     rec.log_summary(table_markdown)
    """

    def __init__(
        self,
        path: Path | None,
        *,
        scenario: Scenario,
        algorithms: list[str],
        application_id: str = "rover-pareto",
    ) -> None:
        self._path = None if path is None else Path(path)
        self._scenario = scenario
        self._algorithms = list(algorithms)
        self._rec: rr.RecordingStream | None = None
        self._episodes: set[str] = set()
        if self._path is None:
            return
        check_rerun_enabled()
        ensure_log_dir(self._path.parent)
        if self._path.exists() and not os.access(self._path, os.W_OK):
            raise InputError(f"recording {self._path} exists and is not writable")

        import rerun as rr

        rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4(), send_properties=True)
        if not rec.is_enabled():
            raise InputError("rerun logging is disabled in this environment (RERUN=off?): no recording "
                             "would be written; pass --no-log to run without one")
        rec.set_log_time_enabled(False)  # sim_time is the only timeline
        try:
            rec.save(self._path, default_blueprint=self._blueprint(scenario))
        except Exception as exc:  # rerun raises a plain exception for an unopenable file
            raise InputError(f"recording {self._path} cannot be written: {exc}") from None
        self._rec = rec
        self._send_properties()

    # -- properties -----------------------------------------------------------------------

    @property
    def path(self) -> Path | None:
        """The ``.rrd`` file, or ``None`` when the recording is disabled."""
        return self._path

    @property
    def enabled(self) -> bool:
        """Whether this recording writes a file and is still open."""
        return self._rec is not None

    # -- context manager ------------------------------------------------------------------

    def __enter__(self) -> RunRecording:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        elif issubclass(exc_type, KeyboardInterrupt):
            self.close(status="interrupted")
        else:
            self.close(status=f"failed: {exc_type.__name__}: {exc}")

    # -- logging --------------------------------------------------------------------------

    def log_plans(self, results: list[PlanResult]) -> None:
        """Log the static world: terrain, obstacles, the sun and every planned path.

        Parameters
        ----------
        results
            The run's plan results; path ``k`` of algorithm ``a`` goes to ``world/plan/a/k``.
        """
        rec = self._rec
        if rec is None:
            return
        import rerun as rr

        cm = self._scenario.costmap
        s = cm.cell_size_m
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        vertices, triangles, colors = terrain_mesh(cm.elevation_m, cm.elevation_norm, s)
        rec.log("world/terrain", rr.Mesh3D(vertex_positions=vertices, triangle_indices=triangles,
                                           vertex_colors=colors), static=True)
        rocks = np.argwhere(cm.obstacle)
        if len(rocks):
            hz = 0.5 * ROCK_HEIGHT_FRACTION * s
            xy = cell_to_world(rocks, s)
            z = cm.elevation_m[rocks[:, 0], rocks[:, 1]] + hz
            rec.log("world/obstacles", rr.Boxes3D(
                centers=np.column_stack([xy, z]), half_sizes=[0.4 * s, 0.4 * s, hz],
                colors=[(95, 60, 45)], fill_mode=rr.components.FillMode.Solid), static=True)
        self._log_sun(rec)
        self._log_endpoints(rec)
        for result in results:
            rgb = _rgb(result.algorithm, self._algorithms)
            for k, metrics in enumerate(result.paths):
                cells = np.asarray(metrics.cells, dtype=np.int64).reshape(-1, 2)
                if len(cells) == 0:
                    continue
                xy = cell_to_world(cells, s)
                z = cm.elevation_m[cells[:, 0], cells[:, 1]] + PLAN_LIFT_M
                label = f"{result.algorithm}-{k}: {metrics.length_m:.1f} m, {metrics.energy_j:.0f} J"
                rec.log(f"world/plan/{result.algorithm}/{k}", rr.LineStrips3D(
                    [np.column_stack([xy, z])], radii=0.03 * s, colors=[rgb], labels=[label],
                    show_labels=False), static=True)

    def _log_sun(self, rec: rr.RecordingStream) -> None:
        import rerun as rr

        sun = self._scenario.sun
        if sun is None:
            return
        cm = self._scenario.costmap
        rows, cols = cm.shape
        span = max(rows, cols) * cm.cell_size_m
        centre = [0.5 * cols * cm.cell_size_m, 0.5 * rows * cm.cell_size_m,
                  float(cm.elevation_m.max()) + 0.1 * span]
        rec.log("world/sun", rr.Arrows3D(
            origins=[centre], vectors=[sun.direction * 0.25 * span], radii=0.01 * span,
            colors=[(255, 200, 0)],
            labels=[f"sun: azimuth {sun.azimuth_deg:g} deg, elevation {sun.elevation_deg:g} deg"]),
            static=True)

    def _log_endpoints(self, rec: rr.RecordingStream) -> None:
        import rerun as rr

        sc = self._scenario
        cm = sc.costmap
        cells = np.array([sc.start, sc.goal], dtype=np.int64)
        xy = cell_to_world(cells, cm.cell_size_m)
        z = cm.elevation_m[cells[:, 0], cells[:, 1]] + PLAN_LIFT_M
        rec.log("world/endpoints", rr.Points3D(
            np.column_stack([xy, z]), radii=0.2 * cm.cell_size_m, colors=[(0, 200, 0), (220, 0, 0)],
            labels=["start", "goal"]), static=True)

    def log_episode(self, index: int, trace: EpisodeTrace) -> None:
        """Log one simulated episode: the rover's pose, its trajectory and its time series.

        Parameters
        ----------
        index
            Position of the episode in the run (0-based); it names an episode whose
            ``<algorithm>-<k>`` name was already used (``<algorithm>-<k>.<index>``).
        trace
            The episode; every series present must have one row per step (``time_s``). A series
            of another length is skipped with a warning rather than failing the run.
        """
        rec = self._rec
        if rec is None:
            return
        import rerun as rr

        name = episode_name(trace)
        if name in self._episodes:
            name = f"{name}.{index}"
        self._episodes.add(name)
        rgb = _rgb(trace.algorithm, self._algorithms)
        rover_path = f"world/rover/{name}"
        self._log_rover_shapes(rec, rover_path, rgb)

        series = trace.series
        steps = trace.steps
        if steps == 0:
            log.warning("episode %s has no recorded steps: only its outcome is logged", name)
        times = np.asarray(series.get("time_s", np.zeros(0)), dtype=np.float64)
        index_col = [rr.TimeColumn(TIMELINE, duration=times)]

        def rows(key: str, width: int | None = None) -> np.ndarray | None:
            value = series.get(key)
            if value is None or steps == 0:
                return None
            arr = np.asarray(value, dtype=np.float64)
            shape_ok = arr.shape == (steps,) if width is None else arr.shape == (steps, width)
            if not shape_ok:
                log.warning("episode %s: series %s has shape %s, expected %d rows: not logged",
                            name, key, arr.shape, steps)
                return None
            return arr

        position = rows("position_m", 3)
        quat = rows("quat_xyzw", 4)
        if position is not None:
            columns: dict[str, Any] = {"translation": position}
            if quat is not None:
                columns["quaternion"] = quat
            rec.send_columns(rover_path, indexes=index_col, columns=rr.Transform3D.columns(**columns))
            stride = max(1, math.ceil(len(position) / _TRAJECTORY_MAX_POINTS))
            line = position[::stride]
            if (len(position) - 1) % stride:
                line = np.vstack([line, position[-1:]])
            rec.log(f"world/trajectory/{name}", rr.LineStrips3D(
                [line], radii=0.02 * self._scenario.costmap.cell_size_m, colors=[_lighter(rgb, 0.3)],
                labels=[f"{name}: {trace.outcome}"], show_labels=False), static=True)

        for quantity, key, sub, label in _SERIES:
            values = rows(key)
            if values is None:
                continue
            entity = f"plots/{quantity}/{name}" + (f"/{sub}" if sub else "")
            planned = sub == "planned"
            colour = _lighter(rgb, 0.55) if planned else (_lighter(rgb, 0.25) if sub == "electrical" else rgb)
            rec.log(entity, rr.SeriesLines(colors=[colour], widths=[1.5 if planned else 2.0],
                                           names=[f"{name} {label}"]), static=True)
            rec.send_columns(entity, indexes=index_col, columns=rr.Scalars.columns(scalars=values))

        end_s = float(times[-1]) if steps else 0.0
        rec.set_time(TIMELINE, duration=end_s)
        level = rr.TextLogLevel.INFO if trace.outcome == "reached" else rr.TextLogLevel.WARN
        text = f"{name}: {trace.outcome}" + (f" ({trace.reason})" if trace.reason else "")
        text += f", {trace.distance_m:.1f} m, {trace.energy_j:.0f} J in {trace.duration_s:.1f} s"
        rec.log("events", rr.TextLog(text, level=level))
        rec.reset_time()

    def _log_rover_shapes(self, rec: rr.RecordingStream, rover_path: str, rgb: tuple[int, int, int]) -> None:
        import rerun as rr

        p: RoverParams = self._scenario.rover
        r = p.wheel_radius_m
        body_half = [0.5 * p.wheelbase_m + 0.2 * r, max(0.5 * p.track_m - 0.7 * r, 0.2 * r), 0.5 * r]
        rec.log(f"{rover_path}/body", rr.Boxes3D(
            centers=[[0.0, 0.0, 0.5 * r]], half_sizes=[body_half], colors=[rgb],
            fill_mode=rr.components.FillMode.Solid), static=True)
        # Panel: 5:4 plate of the rover's panel area, its normal tilted towards the rear.
        length = math.sqrt(p.panel_area_m2 * 1.25)
        width = p.panel_area_m2 / length
        tilt = math.radians(p.panel_tilt_deg)
        rec.log(f"{rover_path}/panel", rr.Boxes3D(
            centers=[[0.0, 0.0, 1.3 * r]], half_sizes=[[0.5 * length, 0.5 * width, 0.004]],
            rotation_axis_angles=[rr.RotationAxisAngle(axis=[0.0, 1.0, 0.0], radians=-tilt)],
            colors=[(25, 40, 115)], fill_mode=rr.components.FillMode.Solid), static=True)
        hx, hy = 0.5 * p.wheelbase_m, 0.5 * p.track_m
        rec.log(f"{rover_path}/wheels", rr.Cylinders3D(
            lengths=[0.8 * r] * 4, radii=[r] * 4,
            centers=[[hx, hy, 0.0], [hx, -hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0]],
            rotation_axis_angles=[rr.RotationAxisAngle(axis=[1.0, 0.0, 0.0], degrees=90.0)] * 4,
            colors=[(40, 40, 40)], fill_mode=rr.components.FillMode.Solid), static=True)

    def log_summary(self, markdown: str) -> None:
        """Log the run's summary (a markdown table of planned vs simulated) to ``summary``."""
        rec = self._rec
        if rec is None:
            return
        import rerun as rr

        rec.log("summary", rr.TextDocument(markdown, media_type=rr.MediaType.MARKDOWN), static=True)

    # -- closing --------------------------------------------------------------------------

    def close(self, status: str = "complete") -> None:
        """Flush and disconnect: the file gets its footer and is complete.

        Idempotent, and safe to call from ``finally`` after an exception or a Ctrl-C; a second
        Ctrl-C while the file is being finished is ignored (in the main thread) so that the
        footer is always written.

        Parameters
        ----------
        status
            Stored as the ``status`` recording property (``complete``, ``interrupted``,
            ``failed: ...``).
        """
        rec = self._rec
        if rec is None:
            return
        self._rec = None
        in_main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if in_main else None
        try:
            try:
                import rerun as rr

                rec.send_property("status", rr.AnyValues(status=status))
            finally:
                rec.flush()
                rec.disconnect()
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous)

    # -- helpers --------------------------------------------------------------------------

    def _send_properties(self) -> None:
        import rerun as rr

        rec = self._rec
        assert rec is not None
        sc = self._scenario
        rows, cols = sc.costmap.shape
        rec.send_recording_name(f"{sc.name} seed {sc.seed}")
        scenario: dict[str, Any] = {
            "name": sc.name, "seed": sc.seed, "algorithms": self._algorithms,
            "rows": rows, "cols": cols, "cell_size_m": sc.costmap.cell_size_m,
            "start": list(sc.start), "goal": list(sc.goal), "gravity_mps2": sc.gravity_mps2,
        }
        if sc.sun is not None:
            scenario["sun_azimuth_deg"] = sc.sun.azimuth_deg
            scenario["sun_elevation_deg"] = sc.sun.elevation_deg
        rec.send_property("scenario", rr.AnyValues(**scenario))
        rec.send_property("software", rr.AnyValues(
            package="rover-pareto", package_version=_package_version("rover-pareto"),
            mujoco=_package_version("mujoco"), rerun=_package_version("rerun-sdk"),
            python=".".join(str(v) for v in sys.version_info[:3])))

    @staticmethod
    def _blueprint(scenario: Scenario) -> Any:
        import rerun.blueprint as rrb

        cm = scenario.costmap
        rows, cols = cm.shape
        width, height = cols * cm.cell_size_m, rows * cm.cell_size_m
        span = max(width, height)
        top = float(cm.elevation_m.max())
        eye = rrb.EyeControls3D(  # from beyond the start corner, looking at the map's centre
            position=[-0.35 * width, -0.35 * height, top + 0.6 * span],
            look_target=[0.5 * width, 0.5 * height, float(cm.elevation_m.mean())], eye_up=[0.0, 0.0, 1.0])

        plots = [
            rrb.TimeSeriesView(origin=f"/plots/{q}", name=title)
            for q, title in (("energy", "Energy (J)"), ("power", "Wheel power (W)"),
                             ("incidence", "Panel incidence"), ("speed", "Speed (m/s)"),
                             ("cross_track", "Cross-track error (m)"))
        ]
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Vertical(
                    rrb.Spatial3DView(origin="/world", name="World", eye_controls=eye),
                    rrb.Tabs(rrb.TextDocumentView(origin="/summary", name="Summary"),
                             rrb.TextLogView(origin="/events", name="Events")),
                    row_shares=[3, 1],
                ),
                rrb.Vertical(*plots),
                column_shares=[3, 2],
            ),
            rrb.TimePanel(timeline=TIMELINE, state="expanded"),
            collapse_panels=False,
        )
