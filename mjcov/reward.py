"""The reward as named terms: pure arithmetic, no physics.

The paper's equation (1), ``r_t = alpha * (C_t - C_{t-1}) - beta * d(s_t, s_{t-1})``, plus
a penalty for each step that ends in contact with a wall or a box. Shaping terms that are
off by default (weight 0) make the reward independent of the map size and make standing
still and bumping cost: new floor in m², a time penalty, a penalty per contact onset, a
potential-based pull towards the nearest floor not yet covered, a penalty on the growth
of the border between covered and uncovered reachable floor (the total variation term of
Jonnarth et al., ICML 2024: it makes leaving islands cost and closing them pay), a
penalty per step spent standing or turning on the spot, a penalty paid once when the
stall limit ends a training episode, and a reward for new floor as a share of the floor
still uncovered (each halving of the uncovered floor pays the same, so a cell pays about
1 / (1 - C) times what it paid at C = 0).
The env returns every term in ``info`` as ``reward_<name>``; the reward is their sum.
"""

from __future__ import annotations

import math

from mjcov.config import RewardConfig

TERMS = ("reward_coverage", "reward_area", "reward_distance", "reward_collision", "reward_time",
         "reward_frontier", "reward_border", "reward_stop", "reward_stall",
         "reward_remaining")
"""Keys of the reward terms in ``info``, in a fixed order."""

REMAINING_FLOOR = 0.01
"""The smallest uncovered share the remaining term divides by (the default goal's 1%), so
that its sum over an episode is at most weight x ln(100)."""


def remaining_gain(coverage: float, gain: float) -> float:
    """ln(1 - C_{t-1}) - ln(1 - C_t), each 1 - C floored at REMAINING_FLOOR: the new floor
    as a share of the floor still uncovered, summed over the steps as a log."""
    before = max(1.0 - (coverage - gain), REMAINING_FLOOR)
    return math.log(before) - math.log(max(1.0 - coverage, REMAINING_FLOOR))


def reward_terms(cfg: RewardConfig, coverage_gain: float, distance: float, in_contact: bool,
                 new_contact: bool = False, new_area: float = 0.0,
                 frontier_gain: float = 0.0, border_growth: float = 0.0,
                 stopped: bool = False, stall_ended: bool = False,
                 coverage: float | None = None) -> dict[str, float]:
    """The named reward terms of one env step.

    ``coverage_gain`` is C_t - C_{t-1} (a fraction), ``new_area`` the same gain in m²,
    ``new_contact`` whether this step's contact began this step, ``frontier_gain`` how
    many metres closer the nearest uncovered reachable floor came (negative: farther),
    ``border_growth`` how many metres longer the border between covered and uncovered
    reachable floor became (negative: shorter), ``stopped`` whether the robot's centre
    moved less than ``cfg.stop_distance`` this step, ``stall_ended`` whether the stall
    limit ends the episode at this step, ``coverage`` C_t (needed by the remaining term:
    ValueError when its weight is on and it is missing)."""
    if cfg.remaining_weight and coverage is None:
        raise ValueError("reward_terms: remaining_weight is on, so coverage (C_t) is needed")
    collision = (cfg.collision_penalty if in_contact else 0.0) + (
        cfg.collision_onset_penalty if new_contact else 0.0)
    return {
        "reward_coverage": cfg.alpha * coverage_gain,
        "reward_area": cfg.area_weight * new_area,
        "reward_distance": -cfg.beta * distance,
        "reward_collision": -collision,
        "reward_time": -cfg.time_penalty,
        "reward_frontier": cfg.frontier_weight * frontier_gain,
        "reward_border": -cfg.border_weight * border_growth,
        "reward_stop": -cfg.stop_penalty if stopped else 0.0,
        "reward_stall": -cfg.stall_penalty if stall_ended else 0.0,
        "reward_remaining": cfg.remaining_weight * remaining_gain(coverage, coverage_gain)
        if cfg.remaining_weight else 0.0,
    }
