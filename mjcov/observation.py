"""The flat observation's layout, the compass and the clock: pure Python and numpy, no
physics.

The env writes each part into its slice (``CoverageEnv.obs_layout``); policies and the
networks read the same layout from a checkpoint.
"""

from __future__ import annotations

import math

import numpy as np

from mjcov.config import EnvConfig
from mjcov.coverage import map_channels

MOTION_FEATURES = ("forward_speed", "yaw_rate", "sin_yaw", "cos_yaw", "last_left", "last_right")
"""Names of the motion part of the observation, in order."""
COMPASS_FEATURES = ("sin_bearing", "cos_bearing", "distance", "any_open")
"""Names of the compass part of the observation (with ``compass``), in order."""


Layout = dict[str, tuple[int, int, tuple[int, ...]]]
"""An observation layout: part name -> (start, stop, shape), as checkpoints save it."""


def obs_layout(cfg: EnvConfig) -> Layout:
    """Name -> (start, stop, shape) of each part of the flat observation."""
    shapes = {"ranges": (cfg.num_rangefinders,), "motion": (len(MOTION_FEATURES),),
              "maps": (len(cfg.map_scales), len(map_channels(cfg.open_map)), cfg.map_size,
                       cfg.map_size)}
    if cfg.compass:  # only then: the layouts of policies trained without it stay the same
        shapes["compass"] = (len(COMPASS_FEATURES),)
    if cfg.stall_clock is not None:
        shapes["clock"] = (1,)
    layout, start = {}, 0
    for name, shape in shapes.items():
        stop = start + math.prod(shape)
        layout[name] = (start, stop, shape)
        start = stop
    return layout


def compass_reading(target: tuple[float, float, float] | None, yaw: float,
                    max_range: float) -> tuple[float, float, float, float]:
    """The compass features for a target at offset (dx, dy) metres and distance d (straight
    or along a route): sin and cos of its bearing from the heading, d / (d + max_range)
    and 1; all 0 without a target."""
    if target is None:
        return 0.0, 0.0, 0.0, 0.0
    dx, dy, d = target
    bearing = math.atan2(dy, dx) - yaw
    return math.sin(bearing), math.cos(bearing), d / (d + max_range), 1.0


def clock_reading(stalled: int, period: int) -> float:
    """The clock feature: the steps in a row without new coverage over ``period``, up to 1."""
    return min(stalled / period, 1.0)


def neighbourhood_counts(cells: np.ndarray) -> np.ndarray:
    """(N0, N1) uint8: how many of each cell's 3 x 3 neighbourhood (itself included) are
    set in the bool grid ``cells``; beyond the edge counts as unset."""
    padded = np.pad(np.asarray(cells, bool), 1).view(np.uint8)  # every step: 3-sums, twice
    rows = padded[:-2] + padded[1:-1] + padded[2:]
    return rows[:, :-2] + rows[:, 1:-1] + rows[:, 2:]


def compass_targets(open_cells: np.ndarray, min_open: int) -> np.ndarray:
    """The open cells a compass may point at: with ``min_open`` > 1, those with at least
    that many open cells in their 3 x 3 neighbourhood, while there are any such patches;
    otherwise (and with 0 or 1) every open cell."""
    if min_open <= 1:
        return open_cells
    patches = open_cells & (neighbourhood_counts(open_cells) >= min_open)
    return patches if patches.any() else open_cells
