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
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from planner.grid import cell_to_world, world_to_cell
from planner.scenarios import Scenario
from sim.physics import meters
from sim.physics.controller import ControllerParams, PathFollower
from sim.physics.measure import measure
from sim.physics.rocks import near_path
from sim.physics.scene import Scene, build_scene
from sim.physics.trace import EpisodeTrace

if TYPE_CHECKING:
    from sim.physics.navigator import NavigationConfig, Navigator, Replan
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
    navigation: NavigationConfig | None = None,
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
    navigation
        Sensing and replanning in that world (:mod:`sim.physics.navigator`); ``None``: the rover
        drives its plan without looking.

    Raises
    ------
    InputError
        For a bad model file or a path off the map (never for a failed drive).
    """
    config = config or EpisodeConfig()

    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    shape, margin = scenario.costmap.shape, config.rock_margin_cells
    paths = np.zeros(shape, dtype=bool)  # the cells of every path so far: rocks exist near them
    paths[cells[:, 0], cells[:, 1]] = True

    def build(new_path: np.ndarray) -> Scene | None:
        """The scene with the rocks near every path so far and ``new_path``, or ``None`` when the rocks
        built already cover the new path."""
        if not (near_path(shape, new_path, margin) & ~near_path(shape, np.argwhere(paths), margin)).any():
            return None
        paths[new_path[:, 0], new_path[:, 1]] = True
        return build_scene(scenario, cells, model_path=model_path, rock_margin_cells=margin,
                           timestep_s=config.timestep_s, crr=crr, truth=truth, rocks_near=np.argwhere(paths))

    scene = build_scene(scenario, cells, model_path=model_path, rock_margin_cells=config.rock_margin_cells,
                        timestep_s=config.timestep_s, crr=crr, truth=truth)
    if truth is None or navigation is None:
        return simulate(scene, scenario, algorithm, path_index, config)
    from sim.physics.navigator import Navigator

    navigator = Navigator(scenario, truth, scene.cells, navigation)
    return simulate(scene, scenario, algorithm, path_index, config, navigator, rebuild=build)


#: A stuck rover with a navigator backs up this fast for this long before it follows its new plan.
RECOVERY_SPEED_MPS = 0.1
RECOVERY_REVERSE_S = 3.0


def _follower(cells: np.ndarray, scenario: Scenario, params: ControllerParams) -> PathFollower:
    """A path follower along the cell centres of ``cells``, slowed on steep segments."""
    cm = scenario.costmap
    seg_slope = np.maximum(cm.slope_deg[cells[:-1, 0], cells[:-1, 1]],
                           cm.slope_deg[cells[1:, 0], cells[1:, 1]]) if len(cells) > 1 else np.zeros(0)
    return PathFollower(cell_to_world(cells, cm.cell_size_m), seg_slope, params)


def _failure(px: float, py: float, qw: float, qx: float, qy: float, cos_tip: float, tip_deg: float,
             width_m: float, height_m: float) -> tuple[str, str] | None:
    """The outcome and reason that end a drive in this state (NaN, tipped over, off the map), if any."""
    if not (px == px and qw == qw):  # NaN
        return "unstable", "state became NaN"
    if 1.0 - 2.0 * (qx * qx + qy * qy) < cos_tip:
        return "tipped", f"body tilted beyond {tip_deg:.0f} deg"
    if not (0.0 <= px <= width_m and 0.0 <= py <= height_m):
        return "left-map", f"rover left the map at ({px:.2f}, {py:.2f}) m"
    return None


def _rotation(qw: float, qx: float, qy: float, qz: float) -> np.ndarray:
    """Body-to-world rotation matrix of a unit quaternion."""
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.array([qw, qx, qy, qz]))
    return mat.reshape(3, 3)


def _transfer(old: mujoco.MjData, model: mujoco.MjModel) -> mujoco.MjData:
    """A fresh ``MjData`` of ``model`` in the state of ``old`` (same joints: only rocks differ)."""
    d = mujoco.MjData(model)
    d.time = old.time
    d.qpos[:] = old.qpos
    d.qvel[:] = old.qvel
    d.act[:] = old.act
    d.ctrl[:] = old.ctrl
    d.qacc_warmstart[:] = old.qacc_warmstart
    mujoco.mj_forward(model, d)
    return d


def simulate(
    scene: Scene, scenario: Scenario, algorithm: str = "", path_index: int = 0,
    config: EpisodeConfig | None = None, navigator: Navigator | None = None,
    rebuild: Callable[[np.ndarray], Scene | None] | None = None,
) -> EpisodeTrace:
    """Run the control loop on a built scene and compute the meters (see the module docstring).

    With a ``navigator`` (a ground-truth world) the rover senses at the sensor's rate and may
    replan; after a replan ``rebuild(cells)`` gives the scene with the rocks near ``cells`` (the new
    path), or ``None`` when the rocks already built cover it; the rover's state is carried over to a
    new scene. The trace's ``extras`` get the navigator's summary.
    """
    config = config or EpisodeConfig()
    m = scene.model
    d = mujoco.MjData(m)
    cm = scenario.costmap
    rover = scenario.rover
    cp = config.controller
    plans = [np.asarray(scene.cells)]
    follower = _follower(plans[0], scenario, cp)
    nstep = int(config.control_period_steps)
    dt_ctrl = nstep * float(m.opt.timestep)
    slowest = cp.max_speed_mps * cp.min_speed_factor
    slack = 1.0 if navigator is None else 2.0  # detours make a replanned drive longer
    timeout_s = config.timeout_factor * slack * follower.length_m / slowest + config.timeout_slack_s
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
    plan_of = np.zeros(max_ticks, dtype=np.int64)
    cmd = np.zeros((max_ticks, 2))
    outcome, reason = "timeout", f"did not reach the goal within {timeout_s:.0f} s"
    n = 0
    recoveries, reverse_until_s = 0, -1.0

    def take(decision: Replan) -> str | None:
        """Follow a replanned path (the rocks near it rebuilt); the planner's reason when there is none."""
        nonlocal follower, scene, m, d, sd, ctrl, snap_prog
        if decision.cells is None:
            return decision.reason
        plans.append(decision.cells)
        follower = _follower(decision.cells, scenario, cp)
        follower.turning = not follower.done  # stop, face the new path's first move, then go
        snap_prog = -1.0
        rebuilt = None if rebuild is None else rebuild(decision.cells)
        if rebuilt is not None:
            scene = rebuilt
            m, d = scene.model, _transfer(d, scene.model)
            sd, ctrl = d.sensordata, d.ctrl
        return None

    sd = ctrl = None
    snap_prog, snap_yaw = -1.0, 0.0
    try:
        mujoco.mj_forward(m, d)
        mujoco.mj_step(m, d, max(1, int(round(config.settle_s / m.opt.timestep))))
        sd = d.sensordata
        ctrl = d.ctrl
        for tick in range(max_ticks):
            buf[tick] = sd
            plan_of[tick] = len(plans) - 1  # (again after a replan below: every row names its plan)
            progress[tick] = follower.progress_m  # (a row that ends the drive keeps the last values)
            seg_of[tick] = follower.seg
            n = tick + 1
            px, py = sd[ip], sd[ip + 1]
            qw, qx, qy, qz = sd[iq], sd[iq + 1], sd[iq + 2], sd[iq + 3]
            failure = _failure(px, py, qw, qx, qy, cos_tip, config.tip_deg, width_m, height_m)
            if failure is not None:
                outcome, reason = failure
                break
            yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
            decision = None
            if navigator is not None and navigator.due(tick * dt_ctrl):
                decision = navigator.sense(tick * dt_ctrl, np.array([px, py]), yaw, _rotation(qw, qx, qy, qz),
                                           follower.seg)
            if decision is not None:
                blocked_reason = take(decision)
                if blocked_reason is not None:
                    outcome, reason = "blocked", blocked_reason
                    break
            plan_of[tick] = len(plans) - 1
            v, w = follower.command(px, py, yaw)
            if tick * dt_ctrl < reverse_until_s:  # backing away from where it got stuck
                v, w = -RECOVERY_SPEED_MPS, 0.0
            progress[tick] = follower.progress_m
            seg_of[tick] = follower.seg
            if follower.done:
                outcome, reason = "reached", "arrived at the goal"
                break
            if tick % stuck_ticks == 0:
                if (snap_prog >= 0.0 and follower.progress_m - snap_prog < config.stuck_progress_m
                        and abs(math.remainder(yaw - snap_yaw, 2 * math.pi)) < 0.1):
                    recovery = None
                    if navigator is not None and recoveries < navigator.config.max_recoveries:
                        recoveries += 1
                        recovery = navigator.recover(tick * dt_ctrl, np.array([px, py]), follower.seg)
                    if recovery is not None:
                        blocked_reason = take(recovery)
                        if blocked_reason is not None:
                            outcome, reason = "blocked", blocked_reason
                            break
                        reverse_until_s = tick * dt_ctrl + RECOVERY_REVERSE_S
                        v, w = -RECOVERY_SPEED_MPS, 0.0
                    else:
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
    trace = measure(scene, scenario, algorithm, path_index, config.motor, outcome, reason,
                    buf[:n], progress[:n], seg_of[:n], cmd[:n], dt_ctrl, plans, plan_of[:n])
    if navigator is not None:
        trace.extras.update(navigator.summary(executed_cells(trace.series["position_m"], cm.cell_size_m)))
        trace.timeline.extend(navigator.events)
    return trace


def executed_cells(position_m: np.ndarray, cell_size_m: float) -> np.ndarray:
    """The cells the rover actually drove through, in order (consecutive repeats dropped)."""
    if len(position_m) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    cells = world_to_cell(np.asarray(position_m)[:, :2], cell_size_m)
    keep = np.ones(len(cells), dtype=bool)
    keep[1:] = np.any(cells[1:] != cells[:-1], axis=1)
    return cells[keep]


def warning_counts(d: mujoco.MjData) -> dict[str, int]:
    """MuJoCo's warning counters by name (``BADQACC``, ...), only those that fired."""
    out = {}
    for name, value in mujoco.mjtWarning.__members__.items():
        if name != "mjNWARNING" and d.warning[int(value)].number:
            out[name.removeprefix("mjWARN_")] = int(d.warning[int(value)].number)
    return out


def _warning_text(d: mujoco.MjData) -> str:
    return "MuJoCo warning: " + ", ".join(f"{k} x{v}" for k, v in warning_counts(d).items())
