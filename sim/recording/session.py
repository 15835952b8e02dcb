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

import os
import signal
import sys
import threading
import uuid
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

from planner.errors import InputError
from sim.recording.blueprint import blueprint
from sim.recording.rrdfile import package_version
from sim.recording.runfiles import ensure_log_dir
from sim.recording.series import episode_name, log_episode
from sim.recording.world import log_world

if TYPE_CHECKING:
    import rerun as rr

    from planner.plan import PlanResult
    from planner.scenarios import Scenario
    from sim.physics.trace import EpisodeTrace

#: Values of the ``RERUN`` environment variable that make the SDK drop all logging.
RERUN_OFF_VALUES = ("off", "0", "false")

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
            rec.save(self._path, default_blueprint=blueprint(scenario))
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
        """Log the static world (:func:`sim.recording.world.log_world`): terrain, rocks, sun, plans."""
        if self._rec is not None:
            log_world(self._rec, self._scenario, results, self._algorithms)

    def log_episode(self, index: int, trace: EpisodeTrace) -> None:
        """Log one simulated episode (:func:`sim.recording.series.log_episode`).

        Parameters
        ----------
        index
            Position of the episode in the run (0-based); it names an episode whose
            ``<algorithm>-<k>`` name was already used (``<algorithm>-<k>.<index>``).
        trace
            The episode.
        """
        if self._rec is None:
            return
        name = episode_name(trace)
        if name in self._episodes:
            name = f"{name}.{index}"
        self._episodes.add(name)
        log_episode(self._rec, self._scenario, self._algorithms, name, trace)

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
        Ctrl-C or a SIGTERM while the file is being finished is ignored (in the main thread) so
        that the footer is always written. A writer that failed (a full disk) is a one-line
        ``InputError``.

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
        ignored = (signal.SIGINT, signal.SIGTERM) if in_main else ()
        previous = {sig: signal.signal(sig, signal.SIG_IGN) for sig in ignored}
        try:
            try:
                import rerun as rr

                rec.send_property("status", rr.AnyValues(status=status))
            finally:
                try:
                    rec.flush()
                finally:
                    rec.disconnect()
        except RuntimeError as exc:  # the file writer stopped (a full disk): one line, no traceback
            raise self._write_failure(exc) from None
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def _write_failure(self, exc: BaseException) -> InputError:
        from sim.recording.runfiles import disk_full

        assert self._path is not None
        if disk_full(self._path.parent):
            return InputError(f"no space left on {self._path.parent} (writing {self._path.name}: "
                              "the recording is incomplete)")
        return InputError(f"recording {self._path} could not be finished: {exc}")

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
            package="rover-pareto", package_version=package_version("rover-pareto"),
            mujoco=package_version("mujoco"), rerun=package_version("rerun-sdk"),
            python=".".join(str(v) for v in sys.version_info[:3])))
