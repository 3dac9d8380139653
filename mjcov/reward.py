"""The reward as named terms: pure arithmetic, no physics.

The paper's equation (1), ``r_t = alpha * (C_t - C_{t-1}) - beta * d(s_t, s_{t-1})``, plus
a penalty for each step that ends in contact with a wall or a box. The env returns every
term in ``info`` as ``reward_<name>``; the reward is their sum.
"""

from __future__ import annotations

from mjcov.config import RewardConfig

TERMS = ("reward_coverage", "reward_distance", "reward_collision")
"""Keys of the reward terms in ``info``, in a fixed order."""


def reward_terms(cfg: RewardConfig, coverage_gain: float, distance: float,
                 in_contact: bool) -> dict[str, float]:
    """The named reward terms of one env step."""
    return {
        "reward_coverage": cfg.alpha * coverage_gain,
        "reward_distance": -cfg.beta * distance,
        "reward_collision": -cfg.collision_penalty if in_contact else 0.0,
    }
