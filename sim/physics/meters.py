"""Meters computed from an episode's recorded samples (vectorised, after the episode).

* Mechanical (motoring-only) wheel power ``sum_i max(tau_i omega_i, 0)``; integrating ``|tau omega|``
  instead would count power circulating between wheels that fight each other while skid-steering.
* Electrical power through a geared DC-motor model per wheel: a motoring wheel draws
  ``tau omega / eta_gear + c tau^2`` (gear losses plus copper losses ``I^2 R`` with
  ``I = tau / (k_t G eta_gear)``, i.e. ``c = R / (k_t G eta_gear)^2``); a braking wheel is
  short-circuit braked and draws nothing (no regeneration).
* Panel incidence ``max(0, n_panel . s)`` from the rover's actual attitude, averaged over time and
  over distance; cross-track distance to the planned polyline; tilt from the body's up axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MotorModel:
    """Per-wheel drive model.

    Attributes
    ----------
    gear_efficiency
        Mechanical efficiency of the gearbox and motor (excluding copper losses).
    copper_w_per_nm2
        Copper loss per squared wheel torque, ``R / (k_t G eta)^2`` in W / (N m)^2.
    """

    gear_efficiency: float = 0.8
    copper_w_per_nm2: float = 0.3

    def electrical_power_w(self, torque_nm: np.ndarray, omega_radps: np.ndarray) -> np.ndarray:
        """Battery power per sample, summed over wheels (last axis)."""
        mech = torque_nm * omega_radps
        wheel = np.where(mech > 0.0, mech / self.gear_efficiency + self.copper_w_per_nm2 * torque_nm**2, 0.0)
        return wheel.sum(axis=-1)


def motoring_power_w(torque_nm: np.ndarray, omega_radps: np.ndarray) -> np.ndarray:
    """Mechanical motoring power per sample, ``sum_i max(tau_i omega_i, 0)``."""
    return np.maximum(torque_nm * omega_radps, 0.0).sum(axis=-1)


def cumulative_energy_j(power_w: np.ndarray, dt_s: float) -> np.ndarray:
    """Cumulative trapezoid integral of a power series sampled every ``dt_s``, starting at 0."""
    if len(power_w) == 0:
        return np.zeros(0)
    return np.concatenate([[0.0], np.cumsum(0.5 * (power_w[1:] + power_w[:-1])) * dt_s])


def incidence(panel_normal_world: np.ndarray, sun_direction: np.ndarray) -> np.ndarray:
    """``max(0, n . s)`` per sample."""
    return np.maximum(0.0, panel_normal_world @ np.asarray(sun_direction, dtype=float))


def step_distances_m(position_m: np.ndarray) -> np.ndarray:
    """Horizontal distance travelled during each sample period (first entry 0)."""
    d = np.diff(position_m[:, :2], axis=0)
    return np.concatenate([[0.0], np.hypot(d[:, 0], d[:, 1])])


def cross_track_m(points_xy: np.ndarray, polyline_xy: np.ndarray) -> np.ndarray:
    """Distance of each point to the nearest point of a polyline (chunked over points)."""
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    poly = np.asarray(polyline_xy, dtype=float).reshape(-1, 2)
    if len(poly) == 1:
        return np.hypot(*(pts - poly[0]).T)
    a = poly[:-1]
    ab = poly[1:] - a
    ab2 = np.maximum((ab**2).sum(axis=1), 1e-12)
    out = np.empty(len(pts))
    for lo in range(0, len(pts), 2048):
        p = pts[lo : lo + 2048, None, :]
        t = np.clip(((p - a) * ab).sum(axis=2) / ab2, 0.0, 1.0)
        near = a + t[..., None] * ab
        out[lo : lo + 2048] = np.sqrt(((p - near) ** 2).sum(axis=2)).min(axis=1)
    return out


def tilt_deg(quat_wxyz: np.ndarray) -> np.ndarray:
    """Angle between the body's up axis and the world's vertical, per sample."""
    q = np.asarray(quat_wxyz, dtype=float)
    upz = 1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2)
    return np.degrees(np.arccos(np.clip(upz, -1.0, 1.0)))
