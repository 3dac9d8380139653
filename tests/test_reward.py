"""Reward terms on hand-computed values."""

import math

import pytest

from mjcov.config import RewardConfig
from mjcov.reward import TERMS, remaining_gain, reward_terms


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


def test_shaping_terms_on_hand_computed_values():
    cfg = RewardConfig(alpha=0.0, beta=0.0, collision_penalty=0.1, collision_onset_penalty=2.0,
                       area_weight=50.0, time_penalty=0.05)
    t = reward_terms(cfg, coverage_gain=0.001, distance=0.03, in_contact=True, new_contact=True,
                     new_area=0.01)
    assert t["reward_area"] == pytest.approx(0.5)
    assert t["reward_collision"] == pytest.approx(-2.1)
    assert t["reward_time"] == pytest.approx(-0.05)
    assert t["reward_coverage"] == 0.0 and t["reward_distance"] == 0.0
    still = reward_terms(cfg, 0.0, 0.0, in_contact=True, new_contact=False)
    assert still["reward_collision"] == pytest.approx(-0.1)


def test_shaping_is_off_by_default():
    t = reward_terms(RewardConfig(), 0.0, 0.0, in_contact=False, new_contact=False, new_area=1.0)
    assert t["reward_area"] == 0.0 and t["reward_time"] == 0.0


@pytest.mark.parametrize("name", ["collision_onset_penalty", "area_weight", "time_penalty",
                                  "border_weight", "stop_penalty", "stop_distance",
                                  "stall_penalty", "remaining_weight"])
def test_bad_shaping_weight_is_rejected(name):
    with pytest.raises(ValueError, match=name):
        RewardConfig(**{name: float("nan")})


def test_frontier_term_is_weight_times_metres_closer():
    cfg = RewardConfig(frontier_weight=2.0)
    assert reward_terms(cfg, 0.0, 0.0, False, frontier_gain=0.05)["reward_frontier"] == (
        pytest.approx(0.1))
    assert reward_terms(cfg, 0.0, 0.0, False, frontier_gain=-1.5)["reward_frontier"] == (
        pytest.approx(-3.0))
    assert reward_terms(RewardConfig(), 0.0, 0.0, False, frontier_gain=1.0)[
        "reward_frontier"] == 0.0
    with pytest.raises(ValueError, match="frontier_weight"):
        RewardConfig(frontier_weight=-1.0)


def test_border_term_is_minus_weight_times_metres_of_border_grown():
    cfg = RewardConfig(border_weight=4.0)
    assert reward_terms(cfg, 0.0, 0.0, False, border_growth=0.3)["reward_border"] == (
        pytest.approx(-1.2))
    assert reward_terms(cfg, 0.0, 0.0, False, border_growth=-0.5)["reward_border"] == (
        pytest.approx(2.0))  # closing an island pays
    assert reward_terms(RewardConfig(), 0.0, 0.0, False, border_growth=1.0)[
        "reward_border"] == 0.0


def test_stop_term_is_minus_the_penalty_on_a_stopped_step_only():
    cfg = RewardConfig(stop_penalty=0.1)
    assert reward_terms(cfg, 0.0, 0.0, False, stopped=True)["reward_stop"] == -0.1
    assert reward_terms(cfg, 0.0, 0.05, False, stopped=False)["reward_stop"] == 0.0
    assert reward_terms(RewardConfig(), 0.0, 0.0, False, stopped=True)["reward_stop"] == 0.0
    for bad in (2.0, 0.0):
        with pytest.raises(ValueError, match="stop_distance"):
            RewardConfig(stop_distance=bad)


def test_stall_term_is_paid_once_when_the_stall_limit_ends_the_episode():
    cfg = RewardConfig(stall_penalty=5.0)
    assert reward_terms(cfg, 0.0, 0.0, False, stall_ended=True)["reward_stall"] == -5.0
    assert reward_terms(cfg, 0.0, 0.0, False, stall_ended=False)["reward_stall"] == 0.0
    assert reward_terms(RewardConfig(), 0.0, 0.0, False, stall_ended=True)["reward_stall"] == 0.0


def test_remaining_term_pays_new_floor_as_a_share_of_what_is_left():
    cfg = RewardConfig(remaining_weight=10.0)
    first = reward_terms(cfg, 0.1, 0.0, False, coverage=0.1)["reward_remaining"]
    assert first == pytest.approx(10.0 * math.log(1.0 / 0.9))  # 0 -> 0.1
    late = reward_terms(cfg, 0.04, 0.0, False, coverage=0.94)["reward_remaining"]
    assert late == pytest.approx(10.0 * math.log(0.1 / 0.06))  # 0.9 -> 0.94: 5 x the first
    past = reward_terms(cfg, 0.02, 0.0, False, coverage=1.0)["reward_remaining"]
    assert past == pytest.approx(10.0 * math.log(0.02 / 0.01))  # 1 - C floored at 0.01
    assert reward_terms(cfg, 0.0, 0.0, False, coverage=0.5)["reward_remaining"] == 0.0
    assert reward_terms(RewardConfig(), 0.1, 0.0, False, coverage=0.1)["reward_remaining"] == 0.0
    assert reward_terms(RewardConfig(), 0.1, 0.0, False)["reward_remaining"] == 0.0
    with pytest.raises(ValueError, match="coverage"):  # not a silent ln(1 + gain)
        reward_terms(cfg, 0.1, 0.0, False)


def test_remaining_gain_sums_to_the_log_of_what_is_left():
    steps = [0.0, 0.3, 0.3, 0.75, 0.9, 0.995]
    total = sum(remaining_gain(c, c - b) for b, c in zip(steps, steps[1:]))
    assert total == pytest.approx(math.log(1.0 / 0.01))  # telescopes; 0.005 floored to 0.01
