"""Rerun recording of a run: one ``.rrd`` file per ``rover run``, to open in the rerun viewer.

A :class:`RunRecording` writes, in this order:

* recording properties (``scenario``: name, seed, grid, sun, algorithms; ``software``: package,
  MuJoCo, rerun and Python versions; ``status`` at close) and a default blueprint (the 3D view
  beside the plots, text summary, time panel on ``sim_time``);
* static geometry (:meth:`RunRecording.log_plans`): ``world`` (RIGHT_HAND_Z_UP, metres),
  ``world/terrain`` (a mesh with one vertex per cell centre, coloured by elevation),
  ``world/obstacles`` (one box per rock cell), ``world/plan/<algorithm>/<k>`` (one line per
  planned path, one colour per algorithm; identical paths side by side), ``world/plan_labels``
  (their names), ``world/elevation_scale`` (the terrain's colour scale) and ``world/sun`` (an
  arrow towards the sun);
* per episode (:meth:`RunRecording.log_episode`), over the ``sim_time`` duration timeline:
  ``world/rover/<episode>`` (Transform3D; static ``body``, ``panel`` and ``wheels`` shapes under
  it, and a ``marker`` arrow and dot that stay visible on a large map),
  ``world/trajectory/<episode>`` (the driven path), ``events/<episode>`` (the outcome with every
  energy named, at the last step; one entity per episode, so the Events view lists them in time
  order) and ``plots/<quantity>/<episode>[/<series>]`` for ``power``, ``energy`` (``planned``
  and ``electrical``: like with like), ``mechanical_energy``, ``incidence`` (``simulated`` and
  ``planned``), ``speed`` and ``cross_track``. Episodes are named ``<algorithm>-<k>`` and all
  start at ``sim_time`` 0, so the rovers of a run drive side by side in the viewer;
* ``summary`` (:meth:`RunRecording.log_summary`): a markdown table of every episode, each energy
  named by what it is (planned, electrical, mechanical), which algorithms share a path and which
  colour is which algorithm; the caller's own table goes to ``tables/run``.

Episodes that drove a path identical to an earlier episode's say so (``same path as ...``) in the
3D labels, the plot legends, the events and the summary, since their curves coincide.

Live viewing (:class:`LiveViewing`, the ``--connect`` and ``--serve-web`` flags of
:func:`add_live_arguments`): the recording is also streamed to a running viewer, or to a gRPC
server and a web viewer in this process, while the ``.rrd`` file is written as usual.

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

import numpy as np

from planner.errors import InputError
from sim.recording.blueprint import blueprint
from sim.recording.navigation import log_navigation
from sim.recording.rrdfile import (  # noqa: F401  (the live-viewing flags, re-exported for rover run)
    DEFAULT_CONNECT_URL,
    LiveViewing,
    add_live_arguments,
    live_from_args,
    package_version,
)
from sim.recording.runfiles import ensure_log_dir
from sim.recording.series import episode_name, log_episode
from sim.recording.truth import log_truth
from sim.recording.world import colour_name, log_world

if TYPE_CHECKING:
    import rerun as rr

    from planner.plan import PlanResult
    from planner.scenarios import Scenario
    from sim.physics.trace import EpisodeTrace
    from sim.world.truth import GroundTruth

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
    live
        Also stream the recording to a viewer while the run goes (:class:`LiveViewing`).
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
        live: LiveViewing | None = None,
        application_id: str = "rover-pareto",
    ) -> None:
        self._path = None if path is None else Path(path)
        self._scenario = scenario
        self._algorithms = list(algorithms)
        self._live = live
        self._rec: rr.RecordingStream | None = None
        self._episodes: set[str] = set()
        self._planned: dict[str, tuple[float, float, float | None]] = {}  # length, energy, incidence
        self._driven: dict[bytes, list[str]] = {}  # planned cells -> episodes that drove them
        self._rows: list[tuple[str, EpisodeTrace, list[str]]] = []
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
            if live is None:
                rec.save(self._path, default_blueprint=blueprint(scenario, self._algorithms))
            else:
                self._open_live(rec, live)
        except InputError:
            raise
        except Exception as exc:  # rerun raises a plain exception for an unopenable file
            raise InputError(f"recording {self._path} cannot be written: {exc}") from None
        self._rec = rec
        self._send_properties()

    def _open_live(self, rec: rr.RecordingStream, live: LiveViewing) -> None:
        import rerun as rr

        assert self._path is not None
        sinks: list[Any] = [rr.FileSink(self._path)]
        if live.connect is not None:
            sinks.append(rr.GrpcSink(live.connect))
        server = None
        if live.serve_web:
            try:
                server = rr.GrpcServerSink(bind_ip=live.bind, port=live.grpc_port)
            except Exception as exc:
                raise InputError(f"--serve-web: cannot serve on {live.bind}:{live.grpc_port}: {exc}") from None
            sinks.append(server)
        rec.set_sinks(*sinks, default_blueprint=blueprint(self._scenario, self._algorithms))
        if server is not None:
            try:
                rr.serve_web_viewer(web_port=live.web_port, open_browser=False, connect_to=server.uri)
            except Exception as exc:
                raise InputError(f"--serve-web: cannot serve the web viewer on port {live.web_port}: {exc}") from None

    # -- properties -----------------------------------------------------------------------

    @property
    def path(self) -> Path | None:
        """The ``.rrd`` file, or ``None`` when the recording is disabled."""
        return self._path

    @property
    def viewer_url(self) -> str | None:
        """The browser address of the run (``--serve-web``), else ``None``."""
        return None if self._live is None or self._path is None else self._live.url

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
        for result in results:
            for k, m in enumerate(result.paths):
                self._planned[f"{result.algorithm}-{k}"] = (m.length_m, m.energy_j, m.solar_incidence)
        if self._rec is not None:
            log_world(self._rec, self._scenario, results, self._algorithms)

    def log_truth(self, truth: GroundTruth) -> None:
        """Log the ground truth the rover drives (:func:`sim.recording.truth.log_truth`)."""
        if self._rec is not None:
            log_truth(self._rec, truth)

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
        cells = np.ascontiguousarray(np.asarray(trace.cells, dtype=np.int64).reshape(-1, 2)).tobytes()
        same_as = list(self._driven.get(cells, [])) if len(trace.cells) else []
        self._driven.setdefault(cells, []).append(name)
        self._rows.append((name, trace, same_as))
        planned = self._planned.get(episode_name(trace))
        log_episode(self._rec, self._scenario, self._algorithms, name, trace,
                    planned_energy_j=None if planned is None else planned[1], same_as=same_as)
        log_navigation(self._rec, self._scenario, self._algorithms, name, trace)

    def log_summary(self, markdown: str) -> None:
        """Log the run's summary to ``summary`` (see :meth:`summary_markdown`); ``markdown``, the
        caller's table, goes to ``tables/run`` (and to ``summary`` when no episode was logged)."""
        rec = self._rec
        if rec is None:
            return
        import rerun as rr

        doc = self.summary_markdown() if self._rows else markdown
        rec.log("summary", rr.TextDocument(doc, media_type=rr.MediaType.MARKDOWN), static=True)
        if self._rows:
            rec.log("tables/run", rr.TextDocument(markdown, media_type=rr.MediaType.MARKDOWN), static=True)

    def summary_markdown(self) -> str:
        """The recording's summary: one row per episode logged, narrow enough for its view.

        Energies are named by what they are and compared like with like: ``planned`` (the
        planner's prediction of the electrical energy) against ``electrical`` (simulated), the
        error between them, and ``mechanical`` (simulated wheel work) beside.
        """
        sc = self._scenario
        lines = [f"### {sc.name} (seed {sc.seed})", "",
                 "| episode | outcome | length m plan / sim | energy J planned / electrical | err | "
                 "mechanical J | incidence plan / sim | time s |",
                 "|---|---|--:|--:|--:|--:|--:|--:|"]
        notes = []
        for name, t, same_as in self._rows:
            planned = self._planned.get(episode_name(t))
            length = f"{planned[0]:.1f} / {t.distance_m:.1f}" if planned else f"{t.distance_m:.1f}"
            if planned and planned[1] > 0:
                energy = f"{planned[1]:.0f} / {t.electrical_energy_j:.0f}"
                err = f"{(planned[1] - t.electrical_energy_j) / t.electrical_energy_j:+.1%}" \
                    if t.electrical_energy_j > 0 else "-"
            else:
                energy, err = f"- / {t.electrical_energy_j:.0f}", "-"
            sim_inc = "-" if t.solar_incidence_distance is None else f"{t.solar_incidence_distance:.3f}"
            plan_inc = "-" if planned is None or planned[2] is None else f"{planned[2]:.3f}"
            shown = f"{name} (= {', '.join(same_as)})" if same_as else name
            lines.append(f"| {shown} | {t.outcome} | {length} | {energy} | {err} | {t.energy_j:.0f} | "
                         f"{plan_inc} / {sim_inc} | {t.duration_s:.1f} |")
            if same_as:
                notes.append(f"**{name}** drove the same path as **{', '.join(same_as)}**: their lines "
                             "and curves coincide (drawn side by side in 3D, thinner on top in the plots).")
        colours = ", ".join(f"{a} {colour_name(a, self._algorithms)}" for a in self._algorithms)
        lines += ["", *notes, "", f"Colours: {colours} (lighter: planned).", "",
                  "Energy: *planned* is the planner's prediction of the electrical energy; *electrical* "
                  "is drawn from the battery in the simulation; *mechanical* is the wheels' work "
                  "(in plots/mechanical_energy, not in a default view)."]
        return "\n".join(lines) + "\n"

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
