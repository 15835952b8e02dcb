"""Every meter of an episode, computed from the samples the control loop recorded (in NumPy, after
the drive): energies (mechanical motoring and electrical), incidence, cross-track error against the
plan each row followed, contacts with map rocks and hidden rocks, the planned series beside them."""

from __future__ import annotations

from typing import Any

import numpy as np

from planner.grid import cell_to_world
from planner.objectives import path_moves_costs
from planner.scenarios import Scenario
from sim.physics import meters
from sim.physics.meters import MotorModel
from sim.physics.scene import WHEELS, Scene
from sim.physics.trace import EpisodeTrace


def _planned_series(scenario: Scenario, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Planned cumulative energy at each waypoint and planned incidence of each segment."""
    sc = scenario
    if len(cells) < 2:
        return np.zeros(len(cells)), None
    moves = path_moves_costs(cells, sc.costmap, sc.rover, sc.sun, sc.gravity_mps2)
    return np.concatenate([[0.0], np.cumsum(moves.energy_j)]), moves.incidence


def measure(
    scene: Scene, scenario: Scenario, algorithm: str, path_index: int, motor: MotorModel,
    outcome: str, reason: str, samples: np.ndarray, progress: np.ndarray, seg_of: np.ndarray,
    cmd: np.ndarray, dt_s: float, plans: list[np.ndarray] | None = None, plan_of: np.ndarray | None = None,
) -> EpisodeTrace:
    """Compute every meter from the recorded samples (see :mod:`sim.physics.episode`).

    ``plans`` are the paths followed in turn (default: the scene's path only) and ``plan_of`` the
    plan each row followed: cross-track error is measured against the row's plan and the planned
    energy continues, plan after plan, from what was predicted when the rover replanned.
    """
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
        plan_of = None if plan_of is None else plan_of[:cut]
        n = cut
    time_s = np.arange(n) * dt_s
    mech = meters.motoring_power_w(torque, omega)
    elec = motor.electrical_power_w(torque, omega)
    energy = meters.cumulative_energy_j(mech, dt_s)
    electrical = meters.cumulative_energy_j(elec, dt_s)
    step_d = meters.step_distances_m(pos) if n else np.zeros(0)
    plans = [np.asarray(scene.cells)] if plans is None else plans
    plan_of = np.zeros(n, dtype=np.int64) if plan_of is None else np.asarray(plan_of[:n], dtype=np.int64)
    xtrack = np.zeros(n)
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
    planned_energy = np.zeros(n)
    planned_inc_series = np.full(n, np.nan)
    offset = 0.0
    for k, cells in enumerate(plans):
        rows = np.flatnonzero(plan_of == k)
        if not len(rows):
            continue
        wp = cell_to_world(cells, scenario.costmap.cell_size_m)
        xtrack[rows] = meters.cross_track_m(pos[rows, :2], wp)
        planned_cum, planned_inc = _planned_series(scenario, cells)
        follower_s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(wp, axis=0).T))]) if len(wp) > 1 \
            else np.zeros(1)
        planned_energy[rows] = offset + np.interp(progress[rows], follower_s, planned_cum)
        offset = float(planned_energy[rows[-1]])
        if planned_inc is not None:
            planned_inc_series[rows] = planned_inc[np.clip(seg_of[rows], 0, len(planned_inc) - 1)]

    inc_mean = inc_dist = None
    inc = np.zeros(n)
    if scene.sun_direction is not None and n:
        inc = meters.incidence(samples[:, ix["panel_normal"]], scene.sun_direction)
        inc_mean = float(inc.mean())
        total = float(step_d.sum())
        inc_dist = float((inc * step_d).sum() / total) if total > 0 else inc_mean
    else:
        planned_inc_series = np.full(n, np.nan)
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
        cells=np.asarray(plans[0]),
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

