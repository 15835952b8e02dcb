"""The path follower without physics: where it stops to turn, pure pursuit, turning in place,
skid-steer mixing and the speed limit on slopes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.physics.controller import ControllerParams, PathFollower, wrap_angle


def _follower(points: list[tuple[float, float]], slope: float = 0.0, **kw: float) -> PathFollower:
    wp = np.array(points, dtype=float)
    return PathFollower(wp, np.full(len(wp) - 1, slope), ControllerParams(**kw))


def test_stops_at_sharp_corners_and_the_goal_only() -> None:
    # east, east, NE (45 deg bend), north-west... (90 deg corner), goal
    f = _follower([(0, 0), (1, 0), (2, 0), (3, 1), (2, 2)])
    assert f.stop == [False, False, True, True]
    assert f.length_m == pytest.approx(2 + 2 * math.sqrt(2))


def test_pure_pursuit_steers_back_to_the_line() -> None:
    f = _follower([(0, 0), (5, 0)])
    v, w = f.command(1.0, 0.2, 0.0)  # left of the line, heading east: turn right
    assert v > 0 and w < 0
    v, w = f.command(1.0, -0.2, 0.0)
    assert w > 0
    assert f.progress_m == pytest.approx(1.0)


def test_turns_in_place_at_a_corner_then_drives_on() -> None:
    f = _follower([(0, 0), (1, 0), (1, 1)])
    v, w = f.command(0.99, 0.0, 0.0)  # arrived at the corner facing east; next leg goes north
    assert f.turning
    assert abs(v) <= 0.1 and w > 0
    v, w = f.command(1.0, 0.0, math.pi / 2)  # now facing north: drive
    assert not f.turning and v > 0


def test_done_at_goal_and_speed_limits() -> None:
    f = _follower([(0, 0), (10, 0)], max_speed_mps=0.5)
    v, _ = f.command(2.0, 0.0, 0.0)
    assert v == pytest.approx(0.5)
    steep = _follower([(0, 0), (10, 0)], slope=25.0, max_speed_mps=0.5, min_speed_factor=0.5)
    v, _ = steep.command(2.0, 0.0, 0.0)
    assert v == pytest.approx(0.25)
    v, _ = f.command(9.99, 0.0, 0.0)
    assert f.done and v == 0.0


def test_wheel_mixing_and_limit() -> None:
    f = _follower([(0, 0), (1, 0)], skid_factor=1.0)
    left, right = f.wheel_speeds(0.5, 0.0, 0.44, 0.1, 8.0)
    assert left == right == pytest.approx(5.0)
    left, right = f.wheel_speeds(0.0, 1.0, 0.44, 0.1, 8.0)  # turn left in place
    assert right == pytest.approx(2.2) and left == pytest.approx(-2.2)
    left, right = f.wheel_speeds(0.8, 2.0, 0.44, 0.1, 8.0)
    assert max(abs(left), abs(right)) == pytest.approx(8.0)
    assert right > left


def test_wrap_angle() -> None:
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-3 * math.pi / 2) == pytest.approx(math.pi / 2)
