"""Path follower for the skid-steer rover: pure pursuit inside the cell corridor, turning in place
at sharp corners, a speed limit that drops on slopes, and skid-steer mixing to wheel speeds.

The planned cell path becomes a polyline through the cell centres. It is cut into legs at every
corner sharper than ``turn_in_place_deg``: the rover stops on that cell centre, turns in place to
the next heading and drives on. Within a leg (straight runs and 45 degree bends, which the
planner's corner rule keeps clear on their inside) it follows a pure-pursuit arc towards a point
``lookahead_m`` ahead along the polyline, never beyond the leg's end; a short lookahead keeps the
corner cut small (a 0.9 m lookahead cut corners by up to 0.9 m and clipped rocks).

Everything here is plain Python floats: the controller runs once per control period inside the
episode loop, whose overhead must stay small next to the physics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def wrap_angle(a: float) -> float:
    """Wrap an angle to ``[-pi, pi)``."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


#: Largest forward speed while holding a corner during a turn in place (m/s), and its gain (1/s).
CREEP_SPEED_MPS = 0.1
CREEP_GAIN_PER_S = 1.0
#: Speed floor added to the braking curve so the rover never stalls short of a stop (m/s).
APPROACH_SPEED_MPS = 0.03
#: Smallest fraction of the speed kept when the lookahead point is off the heading (cos alpha).
MIN_ALIGNMENT_FACTOR = 0.2
#: Smallest distance to the lookahead point in the curvature formula (m; avoids dividing by ~0).
MIN_PURSUIT_DISTANCE_M = 0.05


@dataclass(frozen=True)
class ControllerParams:
    """Tuning of the path follower.

    Attributes
    ----------
    max_speed_mps
        Speed limit on level ground.
    min_speed_factor
        Speed limit on the steepest slope ``slope_ref_deg``, as a fraction of ``max_speed_mps``.
    slope_ref_deg
        Slope at which the speed limit reaches its minimum (linear in between).
    lookahead_m
        Pure-pursuit lookahead distance.
    turn_in_place_deg
        Corners at least this sharp are taken by stopping and turning in place.
    turn_rate_radps
        Maximum yaw rate when turning in place (halved on the steepest slopes). Turning in place
        skids every wheel sideways, so on a slope the rover slides downhill while it turns. With a
        0.4 m wheelbase it slid 0.3 m into a rock on a 15 degree cell between steep rocky
        neighbours; 0.3 rad/s kept it within 0.15 m but cost 15-25 % more energy at Earth gravity
        (copper losses while the wheels scrub). The shorter 0.3 m wheelbase fixed it at 0.6 rad/s.
    heading_gain
        Proportional gain from heading error to yaw rate when turning in place (1/s).
    heading_tolerance_deg
        A turn in place ends when the heading error is below this.
    arrive_tolerance_m
        A leg ends when the rover is this close to its end (or has passed it).
    decel_mps2
        Deceleration used to slow down before a stop.
    skid_factor
        Effective track / geometric track for skid-steer mixing (wheel slip makes it > 1).
    """

    max_speed_mps: float = 0.5
    min_speed_factor: float = 0.5
    slope_ref_deg: float = 25.0
    lookahead_m: float = 0.4
    turn_in_place_deg: float = 60.0
    turn_rate_radps: float = 0.6
    heading_gain: float = 2.0
    heading_tolerance_deg: float = 3.0
    arrive_tolerance_m: float = 0.05
    decel_mps2: float = 0.5
    skid_factor: float = 1.6


class PathFollower:
    """Stateful follower of one polyline.

    Parameters
    ----------
    waypoints_xy
        ``(N, 2)`` world points (cell centres), ``N >= 1``.
    segment_slope_deg
        ``(N - 1,)`` terrain slope of each segment (for the speed limit).
    params
        Tuning.
    """

    def __init__(self, waypoints_xy: np.ndarray, segment_slope_deg: np.ndarray,
                 params: ControllerParams) -> None:
        wp = np.asarray(waypoints_xy, dtype=float).reshape(-1, 2)
        self.params = params
        self.wx = [float(v) for v in wp[:, 0]]
        self.wy = [float(v) for v in wp[:, 1]]
        n = len(wp) - 1
        self.nseg = n
        d = np.diff(wp, axis=0)
        self.seg_len = [float(v) for v in np.hypot(d[:, 0], d[:, 1])]
        self.seg_heading = [float(v) for v in np.arctan2(d[:, 1], d[:, 0])]
        self.seg_start_s = [0.0]
        for length in self.seg_len:
            self.seg_start_s.append(self.seg_start_s[-1] + length)
        slope = np.asarray(segment_slope_deg, dtype=float).reshape(-1)
        frac = np.clip(slope / params.slope_ref_deg, 0.0, 1.0)
        factor = 1.0 - (1.0 - params.min_speed_factor) * frac
        self.seg_speed = [float(v) for v in params.max_speed_mps * factor]
        self.seg_turn_rate = [float(v) for v in params.turn_rate_radps * (1.0 - 0.5 * frac)]
        # stop[i]: the rover stops at the end of segment i (a sharp corner, or the goal).
        limit = math.radians(params.turn_in_place_deg) - 1e-6
        self.stop = [False] * n
        for i in range(n):
            if i == n - 1 or abs(wrap_angle(self.seg_heading[i + 1] - self.seg_heading[i])) >= limit:
                self.stop[i] = True
        self.seg = 0
        self.turning = False
        self.done = n == 0
        self.progress_m = 0.0
        self._tol_rad = math.radians(params.heading_tolerance_deg)

    @property
    def length_m(self) -> float:
        """Length of the polyline."""
        return self.seg_start_s[-1]

    def command(self, x: float, y: float, yaw: float) -> tuple[float, float]:
        """Forward speed (m/s) and yaw rate (rad/s) for the rover at ``(x, y)`` heading ``yaw``.

        Updates the follower's state (current segment, turning, ``progress_m``, ``done``): a turn in
        place at a stop, else pure pursuit along the current leg up to the next stop.
        """
        if self.done:
            return 0.0, 0.0
        if self.turning:
            turn = self._turn_in_place(x, y, yaw)
            if turn is not None:
                return turn
        i, t = self._advance(x, y)
        remaining = self.seg_len[i] - t
        if self.stop[i] and remaining < self.params.arrive_tolerance_m:
            if i == self.nseg - 1:
                self.done = True
                return 0.0, 0.0
            self.seg = i + 1
            self.turning = True
            return self.command(x, y, yaw)
        return self._pursue(x, y, yaw, i, t, remaining)

    def _turn_in_place(self, x: float, y: float, yaw: float) -> tuple[float, float] | None:
        """Turning towards the current segment's heading, holding the corner; ``None`` once aligned."""
        p = self.params
        i = self.seg
        err = wrap_angle(self.seg_heading[i] - yaw)
        if abs(err) < self._tol_rad:
            self.turning = False
            return None
        rate = self.seg_turn_rate[i]
        w = max(-rate, min(rate, p.heading_gain * err))
        # hold the corner point: creep along the heading towards it
        fwd = (self.wx[i] - x) * math.cos(yaw) + (self.wy[i] - y) * math.sin(yaw)
        return max(-CREEP_SPEED_MPS, min(CREEP_SPEED_MPS, CREEP_GAIN_PER_S * fwd)), w

    def _advance(self, x: float, y: float) -> tuple[int, float]:
        """Project on the current segment, advancing through bends that need no stop; the segment
        and the distance along it (updates ``seg`` and ``progress_m``)."""
        i = self.seg
        while True:
            ax, ay = self.wx[i], self.wy[i]
            length = self.seg_len[i]
            t = (x - ax) * math.cos(self.seg_heading[i]) + (y - ay) * math.sin(self.seg_heading[i])
            if t < length or self.stop[i]:
                break
            i += 1
            self.seg = i
        self.progress_m = self.seg_start_s[i] + max(0.0, min(t, length))
        return i, t

    def _pursue(self, x: float, y: float, yaw: float, i: int, t: float, remaining: float) -> tuple[float, float]:
        """Pure pursuit of the lookahead point (not beyond the next stop), slowing to stop there."""
        p = self.params
        j = i
        s_along = max(t, 0.0) + p.lookahead_m
        while s_along > self.seg_len[j] and not self.stop[j]:
            s_along -= self.seg_len[j]
            j += 1
        s_along = min(s_along, self.seg_len[j])
        lx = self.wx[j] + s_along * math.cos(self.seg_heading[j])
        ly = self.wy[j] + s_along * math.sin(self.seg_heading[j])
        dx, dy = lx - x, ly - y
        dist = math.hypot(dx, dy)
        alpha = wrap_angle(math.atan2(dy, dx) - yaw)
        to_stop = remaining  # distance to the next stop along the path, for the approach speed
        k = i
        while not self.stop[k]:
            k += 1
            to_stop += self.seg_len[k]
        v = min(self.seg_speed[i], math.sqrt(2.0 * p.decel_mps2 * max(to_stop, 0.0)) + APPROACH_SPEED_MPS)
        if abs(alpha) > 0.5 * math.pi:  # behind us (overshoot or disturbance): turn towards it
            return 0.0, max(-self.seg_turn_rate[i], min(self.seg_turn_rate[i], p.heading_gain * alpha))
        v *= max(MIN_ALIGNMENT_FACTOR, math.cos(alpha))
        w = 2.0 * v * math.sin(alpha) / max(dist, MIN_PURSUIT_DISTANCE_M)
        return v, w

    def wheel_speeds(self, v: float, w: float, track_m: float, wheel_radius_m: float,
                     limit_radps: float) -> tuple[float, float]:
        """Skid-steer mixing: left and right wheel angular speeds (rad/s), scaled to the limit."""
        half = 0.5 * track_m * self.params.skid_factor
        left = (v - w * half) / wheel_radius_m
        right = (v + w * half) / wheel_radius_m
        peak = max(abs(left), abs(right))
        if peak > limit_radps:
            scale = limit_radps / peak
            left *= scale
            right *= scale
        return left, right
