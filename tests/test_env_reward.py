"""The env's reward terms: they sum to the reward, and the shaping terms telescope."""

import math

import gymnasium as gym
import numpy as np
import pytest

import mjcov
from mjcov.coverage import count_border
from mjcov.reward import TERMS

INFO_KEYS = {"coverage", "path_length", "overlap", "collisions", "ranges", "steps",
             "max_episode_steps", "physics_unstable"}


def make(**kwargs):
    return gym.make(mjcov.ENV_ID, **kwargs)


SHAPED = dict(area_weight=50.0, time_penalty=0.05, collision_onset_penalty=2.0,
              frontier_weight=2.0, border_weight=4.0, stop_penalty=0.1, stall_penalty=5.0,
              remaining_weight=20.0)


@pytest.mark.parametrize("kwargs", [{}, SHAPED], ids=["paper", "shaped"])
def test_reward_terms_sum_info_keys_and_monotone_coverage(kwargs):
    env = make(**kwargs)
    obs, info = env.reset(seed=1)
    area = env.unwrapped.layout.reachable_area
    assert INFO_KEYS <= set(info)
    rng = np.random.default_rng(0)
    last = info["coverage"]
    for t in range(300):
        action = np.array([1.0, 1.0]) if t % 40 < 30 else rng.uniform(-1, 1, 2)
        obs, r, te, tr, info = env.step(action)
        assert INFO_KEYS <= set(info)
        assert r == pytest.approx(sum(info[k] for k in TERMS), abs=1e-12)
        if kwargs:  # new floor in m² is the coverage gain times the reachable area
            assert info["reward_area"] / 50.0 == pytest.approx(
                info["reward_coverage"] / 100.0 * area, abs=1e-12)
            assert info["reward_time"] == -0.05
        assert 0.0 <= info["coverage"] <= 1.0 and info["coverage"] >= last
        assert env.observation_space.contains(obs)
        last = info["coverage"]
        if te or tr:
            break
    assert info["path_length"] > 1.0 and info["coverage"] > 0.02


def test_frontier_term_telescopes_to_the_change_in_distance():
    env = make(frontier_weight=2.0).unwrapped
    env.reset(seed=4)
    first, total = env._frontier, 0.0
    assert first > 0.0  # the start footprint is covered; the nearest open cell lies beyond
    rng = np.random.default_rng(1)
    for _ in range(200):
        *_, info = env.step(rng.uniform(-1, 1, 2))
        total += info["reward_frontier"]
    x, y, _ = env.sim.pose()
    last = env.grid.nearest_uncovered(x, y, env.config.world.cell_size)
    assert total == pytest.approx(2.0 * (first - last), abs=1e-9)
    off = make().unwrapped
    off.reset(seed=4)
    assert off._frontier == 0.0  # weight 0: not computed


def test_border_term_telescopes_to_the_change_in_border_length():
    env = make(border_weight=4.0).unwrapped
    env.reset(seed=4)
    first, total, cell = env.grid.border_edges, 0.0, env.config.world.cell_size
    assert first > 0  # the start footprint's edge
    rng = np.random.default_rng(1)
    for t in range(300):
        action = np.array([1.0, 0.9]) if t % 60 < 45 else rng.uniform(-1, 1, 2)
        *_, info = env.step(action)
        total += info["reward_border"]
    direct = count_border(env.grid.covered_grid(), env.layout.reachable)
    assert env.grid.border_edges == direct != first
    assert total == pytest.approx(-4.0 * (env.grid.border_edges - first) * cell, abs=1e-9)
    off = make().unwrapped
    off.reset(seed=4)
    assert not off.grid.tracks_border and off.grid.border_edges == 0  # weight 0: not tracked


def test_border_weight_changes_only_its_own_term():
    """The border term reads the true map: it must not reach the observation, and the other
    terms (and so runs without it) must stay bit for bit what they were."""
    on, off = make(border_weight=4.0, compass=True), make(compass=True)
    o1, _ = on.reset(seed=7)
    o2, _ = off.reset(seed=7)
    rng = np.random.default_rng(2)
    moved = False
    for _ in range(200):
        action = rng.uniform(-1, 1, 2)
        o1, r1, *_, i1 = on.step(action)
        o2, r2, *_, i2 = off.step(action)
        assert np.array_equal(o1, o2)
        assert all(i1[k] == i2[k] for k in TERMS if k != "reward_border")
        assert i2["reward_border"] == 0.0 and r2 == sum(i2[k] for k in TERMS)
        moved |= i1["reward_border"] != 0.0
    assert moved


def test_stop_term_charges_standing_and_turning_on_the_spot_not_driving():
    """Zero torques: the robot stands (every step past its settling is charged); equal and
    opposite torques turn it on the spot (charged too); full torque drives (not charged).
    No boxes: a box in the way would stop the driving robot, which is then rightly charged
    (seed 2 with boxes drove into one with mujoco 4.0.1 and 4.2.0, not with 4.1.0)."""
    env = make(stop_penalty=0.1, num_obstacles=0).unwrapped
    stops = {}
    for name, action in (("stand", (0.0, 0.0)), ("turn", (-0.6, 0.6)), ("drive", (1.0, 1.0))):
        env.reset(seed=2)
        infos = [env.step(np.array(action))[4] for _ in range(30)]
        assert infos[-1]["collisions"] == 0, f"{name}: the robot touched something"
        stops[name] = [i["reward_stop"] for i in infos[10:]]  # past the start-up
    assert all(t == -0.1 for t in stops["stand"]) and all(t == -0.1 for t in stops["turn"])
    assert all(t == 0.0 for t in stops["drive"])


def test_stall_term_is_paid_on_the_step_the_stall_limit_ends_the_episode():
    """Zero torques: no new floor after the first step, so the 20th step after it ends the
    episode, and only that step pays the stall penalty (in the reward too)."""
    env = make(stall_limit=20, stall_penalty=5.0).unwrapped
    env.reset(seed=2)
    steps = []
    truncated = False
    while not truncated:
        _, reward, _, truncated, info = env.step(np.zeros(2))
        steps.append((info["reward_stall"], reward, sum(info[k] for k in TERMS)))
    assert [s for s, _, _ in steps[:-1]] == [0.0] * (len(steps) - 1) and steps[-1][0] == -5.0
    assert steps[-1][1] == pytest.approx(steps[-1][2]) and 20 <= len(steps) < 40
    env = make(stall_penalty=5.0).unwrapped  # no stall limit: never paid
    env.reset(seed=2)
    assert all(env.step(np.zeros(2))[4]["reward_stall"] == 0.0 for _ in range(60))


def test_remaining_term_telescopes_to_the_log_of_the_uncovered_share():
    env = make(remaining_weight=20.0).unwrapped
    _, info = env.reset(seed=4)
    first, total = info["coverage"], 0.0
    assert first > 0.0  # the start footprint is covered
    for t in range(200):
        *_, info = env.step(np.array([1.0, 0.6 if t % 50 < 25 else 1.0]))
        total += info["reward_remaining"]
    assert info["coverage"] > first + 0.02
    assert total == pytest.approx(20.0 * math.log((1 - first) / (1 - info["coverage"])),
                                  abs=1e-9)
