"""Reward terms on hand-computed values."""

import pytest

from mjcov.config import RewardConfig
from mjcov.reward import TERMS, reward_terms


def test_paper_equation_one_and_collision_term():
    cfg = RewardConfig(alpha=100.0, beta=0.5, collision_penalty=2.0)
    t = reward_terms(cfg, coverage_gain=0.01, distance=0.04, in_contact=True)
    assert t["reward_coverage"] == pytest.approx(1.0)
    assert t["reward_distance"] == pytest.approx(-0.02)
    assert t["reward_collision"] == pytest.approx(-2.0)
    assert tuple(t) == TERMS


def test_no_contact_no_penalty():
    t = reward_terms(RewardConfig(), 0.0, 0.0, in_contact=False)
    assert sum(t.values()) == 0.0


def test_bad_weight_is_rejected():
    with pytest.raises(ValueError, match="beta"):
        RewardConfig(beta=-1.0)
