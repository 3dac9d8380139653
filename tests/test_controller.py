"""The waypoint tracker on hand-computed poses."""

import math

import pytest

from mjcov.controller import track, wrap_angle


def test_wrap_angle():
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-3 * math.pi / 2) == pytest.approx(math.pi / 2)


def test_straight_ahead_drives_both_wheels_equally():
    left, right = track(0.0, 0.0, 0.0, 1.0, 0.0)
    assert left == right == 1.0


def test_waypoint_behind_turns_on_the_spot_towards_it():
    left, right = track(0.0, 0.0, 0.0, 0.0, 1.0)  # 90 degrees to the left
    assert left == -right and right > 0


def test_small_error_steers_while_driving():
    left, right = track(0.0, 0.0, 0.0, 1.0, -0.1)  # slightly to the right
    assert left > right > 0


def test_commands_stay_in_range():
    for wx, wy in [(5, 5), (-3, 0.1), (0.01, 0.0), (0, -4)]:
        left, right = track(0.2, 0.3, 2.0, wx, wy)
        assert -1 <= left <= 1 and -1 <= right <= 1
