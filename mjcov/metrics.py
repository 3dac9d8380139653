"""Episode metrics from a coverage curve and a path: pure numpy, no physics.

mjcov.evaluate puts them in each episode's record; they get unit tests on hand-computed
values (tests/test_evaluate.py).
"""

from __future__ import annotations

import numpy as np

STOP_WINDOW = 50
"""Env steps (5 s at the default 0.1 s step) over which a robot that moved less than
STOP_RADIUS counts as stopped."""
STOP_RADIUS = 0.05
"""Metres: how far a stopped robot's centre may have moved in STOP_WINDOW steps."""


def first_step(curve: list[tuple[int, float]], level: float) -> int | None:
    """The first step at which coverage reached ``level``, or None."""
    return next((s for s, c in curve if c >= level), None)


def stopped_mask(path: list[tuple[float, float]], window: int = STOP_WINDOW,
                 radius: float = STOP_RADIUS) -> np.ndarray:
    """For each step from ``window`` on, whether the robot's centre was within ``radius``
    of where it stood ``window`` steps before: standing, or turning or rocking on the spot.
    ``path`` holds the position at the start and after each step; entry k is about the
    position after step ``window + k``."""
    if len(path) <= window:
        return np.zeros(0, dtype=bool)
    xy = np.asarray(path, dtype=float)
    return np.hypot(*(xy[window:] - xy[:-window]).T) < radius


def stopped_steps(path: list[tuple[float, float]], window: int = STOP_WINDOW,
                  radius: float = STOP_RADIUS) -> int:
    """How many steps ``stopped_mask`` marks. A policy that gives up before the floor is
    covered shows here (docs/learning-log.md, fourteenth session)."""
    return int(np.count_nonzero(stopped_mask(path, window, radius)))
