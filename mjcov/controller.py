"""The waypoint-tracking controller shared by every classical planner: pure arithmetic.

Turns (pose, waypoint) into normalised wheel torques for the diff-drive robot. Its
motors have viscous wheel damping, so a steady torque is a steady wheel speed: the
controller commands wheel speeds directly, ``left = v - w``, ``right = v + w``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TrackerConfig:
    """Gains of the waypoint tracker."""

    turn_in_place: float = 0.6
    """Heading error in radians above which the robot turns on the spot first."""
    heading_gain: float = 1.2
    """Turn command per radian of heading error."""
    slow_radius: float = 0.25
    """Distance in metres within which the forward command ramps down to the waypoint."""
    min_forward: float = 0.25
    """Smallest forward command while driving, so the robot never crawls."""


def wrap_angle(a: float) -> float:
    """``a`` wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def track(x: float, y: float, yaw: float, wx: float, wy: float,
          cfg: TrackerConfig = TrackerConfig()) -> tuple[float, float]:
    """Left and right torque commands in [-1, 1] that drive from (x, y, yaw) to (wx, wy)."""
    dx, dy = wx - x, wy - y
    dist = math.hypot(dx, dy)
    err = wrap_angle(math.atan2(dy, dx) - yaw)
    turn = max(-1.0, min(1.0, cfg.heading_gain * err))
    if abs(err) > cfg.turn_in_place:
        forward = 0.0
    else:
        ramp = min(1.0, dist / cfg.slow_radius)
        forward = max(cfg.min_forward, ramp) * (1.0 - abs(err) / cfg.turn_in_place * 0.5)
    left, right = forward - turn, forward + turn
    scale = max(1.0, abs(left), abs(right))
    return left / scale, right / scale
