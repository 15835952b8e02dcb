"""Drive the rover along one planned path in MuJoCo and measure what it really cost.

``run_episode(scenario, cells)`` builds the scene (:mod:`sim.physics.scene`), lets the rover settle,
then runs the control loop: every ``control_period_steps`` physics steps it records the sensor
vector into a preallocated array, asks the :class:`~sim.physics.controller.PathFollower` for a speed and
yaw rate, mixes them into wheel speeds and checks for failures. Everything else (energy, incidence,
cross-track error, contacts) is computed from the recorded samples afterwards, in NumPy, so the
loop costs little next to the physics.

Outcomes (:data:`sim.physics.trace.OUTCOMES`): ``reached`` (the follower arrived at the goal cell centre),
``tipped`` (body tilt beyond ``tip_deg``), ``stuck`` (less than ``stuck_progress_m`` of progress
along the path and no turning for ``stuck_window_s``), ``timeout``, ``left-map`` and
``unstable`` (NaN state, a MuJoCo warning, or a MuJoCo error). A failed episode is a result with
its reason, never an exception; only bad input (a bad model file, a path off the map) raises
:class:`~planner.errors.InputError`.

Series in the trace beyond those :class:`~sim.physics.trace.EpisodeTrace` lists: ``electrical_power_w``,
``progress_m`` (arc length along the planned polyline), ``tilt_deg``, ``rock_contact`` (0/1 per row)
and ``wheel_cmd_radps`` (``(T, 2)`` left/right wheel speed commanded for the period that starts at
that row). Rows are sampled once per control period, after the physics steps; energies integrate
the sampled power with the trapezoid rule.

MuJoCo is deterministic and nothing here draws random numbers: the same scenario, path and
configuration give the same trace.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from planner.grid import cell_to_world
from planner.objectives import path_moves_costs
from planner.scenarios import Scenario
from sim.physics import meters
from sim.physics.controller import ControllerParams, PathFollower
from sim.physics.scene import WHEELS, Scene, build_scene
from sim.physics.trace import EpisodeTrace

if TYPE_CHECKING:
    from sim.world.truth import GroundTruth


@dataclass(frozen=True)
class EpisodeConfig:
    """Settings of one episode.

    Attributes
    ----------
    control_period_steps
        Physics steps per control period (the control period is an integer multiple of the
        timestep by construction).
    timestep_s
        Physics timestep; ``None`` keeps the rover file's (0.005 s).
    settle_s
        Time the rover stands still after being dropped, before control starts (not recorded).
    controller, motor
        Path follower tuning and drive model.
    rock_margin_cells
        Rocks are built within this many cells of the path (``None``: all rocks).
    tip_deg
        Body tilt counted as a tip-over.
    stuck_window_s, stuck_progress_m
        ``stuck`` when progress over a window is below this and the heading did not change.
    timeout_slack_s, timeout_factor
        Time limit: ``timeout_factor`` x the path's time at the slowest speed limit, plus slack.
    """

    control_period_steps: int = 8
    timestep_s: float | None = None
    settle_s: float = 0.5
    controller: ControllerParams = field(default_factory=ControllerParams)
    motor: meters.MotorModel = field(default_factory=meters.MotorModel)
    rock_margin_cells: int | None = 3
    tip_deg: float = 50.0
    stuck_window_s: float = 15.0
    stuck_progress_m: float = 0.1
    timeout_factor: float = 3.0
    timeout_slack_s: float = 60.0


def run_episode(
    scenario: Scenario,
    cells: np.ndarray,
    algorithm: str = "",
    path_index: int = 0,
    config: EpisodeConfig | None = None,
    model_path: Path | str | None = None,
    crr: float | None = None,
    truth: GroundTruth | None = None,
) -> EpisodeTrace:
    """Build the scene of ``cells`` on ``scenario`` and drive it; see the module docstring.

    Parameters
    ----------
    scenario
        Costmap, rover, sun, gravity.
    cells
        ``(N, 2)`` planned cell path from start to goal.
    algorithm, path_index
        Labels copied into the trace.
    config
        Episode settings (default :class:`EpisodeConfig`).
    model_path
        Rover MJCF override.
    crr
        Rolling resistance of the wheel contacts (default: the model file's).
    truth
        The ground-truth world to drive (``None``: the map is the world); see
        :func:`sim.physics.scene.build_scene`.

    Raises
    ------
    InputError
        For a bad model file or a path off the map (never for a failed drive).
    """
    config = config or EpisodeConfig()
    scene = build_scene(scenario, cells, model_path=model_path,
                        rock_margin_cells=config.rock_margin_cells, timestep_s=config.timestep_s,
                        crr=crr, truth=truth)
    return simulate(scene, scenario, algorithm, path_index, config)


def _planned_series(scenario: Scenario, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Planned cumulative energy at each waypoint and planned incidence of each segment."""
    sc = scenario
    if len(cells) < 2:
        return np.zeros(len(cells)), None
    moves = path_moves_costs(cells, sc.costmap, sc.rover, sc.sun, sc.gravity_mps2)
    return np.concatenate([[0.0], np.cumsum(moves.energy_j)]), moves.incidence


def simulate(
    scene: Scene, scenario: Scenario, algorithm: str = "", path_index: int = 0,
    config: EpisodeConfig | None = None,
) -> EpisodeTrace:
    """Run the control loop on a built scene and compute the meters (see the module docstring)."""
    config = config or EpisodeConfig()
    m = scene.model
    d = mujoco.MjData(m)
    cells = scene.cells
    cm = scenario.costmap
    rover = scenario.rover
    wp = cell_to_world(cells, cm.cell_size_m)
    seg_slope = np.maximum(cm.slope_deg[cells[:-1, 0], cells[:-1, 1]],
                           cm.slope_deg[cells[1:, 0], cells[1:, 1]]) if len(cells) > 1 else np.zeros(0)
    cp = config.controller
    follower = PathFollower(wp, seg_slope, cp)
    nstep = int(config.control_period_steps)
    dt_ctrl = nstep * float(m.opt.timestep)
    slowest = cp.max_speed_mps * cp.min_speed_factor
    timeout_s = config.timeout_factor * follower.length_m / slowest + config.timeout_slack_s
    max_ticks = int(timeout_s / dt_ctrl) + 1
    limit = float(np.min(np.abs(m.actuator_ctrlrange[scene.wheel_actuators])))
    ip, iq = scene.sensor["position"].start, scene.sensor["orientation"].start  # (x, y, z), (w, x, y, z)
    width_m, height_m = scene.map_size_m
    cos_tip = math.cos(math.radians(config.tip_deg))
    stuck_ticks = max(1, int(round(config.stuck_window_s / dt_ctrl)))
    warn_ticks = 100
    track, radius = rover.track_m, rover.wheel_radius_m

    buf = np.empty((max_ticks, m.nsensordata))
    progress = np.empty(max_ticks)
    seg_of = np.empty(max_ticks, dtype=np.int64)
    cmd = np.zeros((max_ticks, 2))
    outcome, reason = "timeout", f"did not reach the goal within {timeout_s:.0f} s"
    n = 0
    try:
        mujoco.mj_forward(m, d)
        mujoco.mj_step(m, d, max(1, int(round(config.settle_s / m.opt.timestep))))
        sd = d.sensordata
        ctrl = d.ctrl
        snap_prog, snap_yaw = -1.0, 0.0
        for tick in range(max_ticks):
            buf[tick] = sd
            n = tick + 1
            px, py = sd[ip], sd[ip + 1]
            qw, qx, qy, qz = sd[iq], sd[iq + 1], sd[iq + 2], sd[iq + 3]
            if not (px == px and qw == qw):  # NaN
                outcome, reason = "unstable", "state became NaN"
                break
            if 1.0 - 2.0 * (qx * qx + qy * qy) < cos_tip:
                outcome, reason = "tipped", f"body tilted beyond {config.tip_deg:.0f} deg"
                break
            if not (0.0 <= px <= width_m and 0.0 <= py <= height_m):
                outcome, reason = "left-map", f"rover left the map at ({px:.2f}, {py:.2f}) m"
                break
            yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
            v, w = follower.command(px, py, yaw)
            progress[tick] = follower.progress_m
            seg_of[tick] = follower.seg
            if follower.done:
                outcome, reason = "reached", "arrived at the goal"
                break
            if tick % stuck_ticks == 0:
                if (snap_prog >= 0.0 and follower.progress_m - snap_prog < config.stuck_progress_m
                        and abs(math.remainder(yaw - snap_yaw, 2 * math.pi)) < 0.1):
                    outcome = "stuck"
                    reason = (f"less than {config.stuck_progress_m} m of progress in "
                              f"{config.stuck_window_s:.0f} s at {follower.progress_m:.1f} m")
                    break
                snap_prog, snap_yaw = follower.progress_m, yaw
            if tick % warn_ticks == 0 and any(wn.number for wn in d.warning):
                outcome, reason = "unstable", _warning_text(d)
                break
            wl, wr = follower.wheel_speeds(v, w, track, radius, limit)
            cmd[tick, 0] = wl
            cmd[tick, 1] = wr
            scene.drive(ctrl, wl, wr)
            mujoco.mj_step(m, d, nstep)
        if outcome != "unstable" and any(wn.number for wn in d.warning):
            outcome, reason = "unstable", _warning_text(d)
    except mujoco.FatalError as exc:  # pragma: no cover - depends on MuJoCo internals
        outcome, reason = "unstable", f"MuJoCo error: {exc}"
    return _trace(scene, scenario, algorithm, path_index, config, outcome, reason,
                  buf[:n], progress[:n], seg_of[:n], cmd[:n], dt_ctrl)


def warning_counts(d: mujoco.MjData) -> dict[str, int]:
    """MuJoCo's warning counters by name (``BADQACC``, ...), only those that fired."""
    out = {}
    for name, value in mujoco.mjtWarning.__members__.items():
        if name != "mjNWARNING" and d.warning[int(value)].number:
            out[name.removeprefix("mjWARN_")] = int(d.warning[int(value)].number)
    return out


def _warning_text(d: mujoco.MjData) -> str:
    return "MuJoCo warning: " + ", ".join(f"{k} x{v}" for k, v in warning_counts(d).items())


def _trace(
    scene: Scene, scenario: Scenario, algorithm: str, path_index: int, config: EpisodeConfig,
    outcome: str, reason: str, samples: np.ndarray, progress: np.ndarray, seg_of: np.ndarray,
    cmd: np.ndarray, dt_s: float,
) -> EpisodeTrace:
    """Compute every meter from the recorded samples."""
    ix = scene.sensor
    n = len(samples)
    pos = samples[:, ix["position"]]
    quat_wxyz = samples[:, ix["orientation"]]
    torque = np.stack([samples[:, ix[f"torque_{w}"]][:, 0] for w in WHEELS], axis=1)
    omega = np.stack([samples[:, ix[f"omega_{w}"]][:, 0] for w in WHEELS], axis=1)
    finite = bool(np.isfinite(samples).all())
    if not finite:  # keep the numbers JSON-able: cut at the first bad sample
        good = np.isfinite(samples).all(axis=1)
        cut = int(np.argmin(good)) if not good.all() else n
        pos, quat_wxyz, torque, omega = pos[:cut], quat_wxyz[:cut], torque[:cut], omega[:cut]
        progress, seg_of, samples, cmd = progress[:cut], seg_of[:cut], samples[:cut], cmd[:cut]
        n = cut
    time_s = np.arange(n) * dt_s
    mech = meters.motoring_power_w(torque, omega)
    elec = config.motor.electrical_power_w(torque, omega)
    energy = meters.cumulative_energy_j(mech, dt_s)
    electrical = meters.cumulative_energy_j(elec, dt_s)
    step_d = meters.step_distances_m(pos) if n else np.zeros(0)
    wp = cell_to_world(scene.cells, scenario.costmap.cell_size_m)
    xtrack = meters.cross_track_m(pos[:, :2], wp) if n else np.zeros(0)
    tilt = meters.tilt_deg(quat_wxyz) if n else np.zeros(0)
    vel = samples[:, ix["velocity"]] if n else np.zeros((0, 3))
    speed = np.hypot(vel[:, 0], vel[:, 1])
    contact = samples[:, ix["rock_contact"]][:, 0] > 0 if n else np.zeros(0, dtype=bool)
    contacts = _onsets(contact)
    extras: dict[str, Any] = {}
    for key, sensor in (("hazard_contacts", "hazard_contact"), ("drivable_contacts", "drivable_contact")):
        if sensor in ix:
            extras[key] = _onsets(samples[:, ix[sensor]][:, 0] > 0 if n else np.zeros(0, dtype=bool))
    if extras.get("hazard_contacts") and outcome != "reached":
        reason += f" ({extras['hazard_contacts']} contact(s) with hidden hazard rocks)"
    planned_cum, planned_inc = _planned_series(scenario, scene.cells)
    follower_s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(wp, axis=0).T))]) if len(wp) > 1 \
        else np.zeros(1)
    planned_energy = np.interp(progress, follower_s, planned_cum) if n else np.zeros(0)

    inc_mean = inc_dist = None
    inc = np.zeros(n)
    planned_inc_series = np.full(n, np.nan)
    if scene.sun_direction is not None and n:
        inc = meters.incidence(samples[:, ix["panel_normal"]], scene.sun_direction)
        inc_mean = float(inc.mean())
        total = float(step_d.sum())
        inc_dist = float((inc * step_d).sum() / total) if total > 0 else inc_mean
        if planned_inc is not None:
            planned_inc_series = planned_inc[np.clip(seg_of, 0, len(planned_inc) - 1)]
    quat_xyzw = quat_wxyz[:, [1, 2, 3, 0]]
    series = {
        "time_s": time_s,
        "position_m": pos,
        "quat_xyzw": quat_xyzw,
        "wheel_power_w": mech,
        "electrical_power_w": elec,
        "energy_j": energy,
        "electrical_energy_j": electrical,
        "planned_energy_j": planned_energy,
        "incidence": inc,
        "planned_incidence": planned_inc_series,
        "speed_mps": speed,
        "cross_track_m": xtrack,
        "progress_m": progress,
        "tilt_deg": tilt,
        "rock_contact": contact.astype(np.int8),
        "wheel_cmd_radps": cmd,
    }
    return EpisodeTrace(
        algorithm=algorithm,
        path_index=int(path_index),
        cells=np.asarray(scene.cells),
        outcome=outcome,
        reason=reason,
        distance_m=float(step_d.sum()),
        energy_j=float(energy[-1]) if n else 0.0,
        electrical_energy_j=float(electrical[-1]) if n else 0.0,
        solar_incidence=inc_mean,
        solar_incidence_distance=inc_dist,
        duration_s=float(time_s[-1]) if n else 0.0,
        max_cross_track_m=float(xtrack.max()) if n else 0.0,
        rms_cross_track_m=float(np.sqrt(np.mean(xtrack**2))) if n else 0.0,
        rock_contacts=contacts,
        max_tilt_deg=float(tilt.max()) if n else 0.0,
        series=series,
        extras=extras,
    )


def _onsets(flag: np.ndarray) -> int:
    """Number of times a 0/1 series switches on (a contact counted once however long it lasts)."""
    return int(np.count_nonzero(flag[1:] & ~flag[:-1]) + (1 if len(flag) and flag[0] else 0))

