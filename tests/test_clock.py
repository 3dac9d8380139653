"""The clock part of the observation: steps in a row without new coverage."""

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mjcov.config import POLICY_ARGS
from mjcov.env import CoverageEnv
from mjcov.observation import clock_reading
from mjcov.rollout import CheckpointPolicy, make_env, rollout
from mjcov.vector import CoverageVectorEnv
from policy_files import write_policy

MAPS = {"map_size": 6, "map_scales": (1, 2, 4, 8, 16)}
STAND = np.zeros(2, np.float32)


def test_clock_reading_by_hand():
    assert clock_reading(0, 10) == 0.0
    assert clock_reading(3, 10) == pytest.approx(0.3)
    assert clock_reading(10, 10) == 1.0
    assert clock_reading(250, 10) == 1.0


def test_clock_is_off_by_default_and_goes_last():
    plain, timed = CoverageEnv(compass=True, **MAPS), CoverageEnv(compass=True, stall_clock=5,
                                                                  **MAPS)
    assert "clock" not in plain.obs_layout
    assert {k: v for k, v in timed.obs_layout.items() if k != "clock"} == plain.obs_layout
    start = plain.observation_space.shape[0]
    assert timed.obs_layout["clock"] == (start, start + 1, (1,))
    assert timed.observation_space.shape == (start + 1,)
    assert "stall_clock" in POLICY_ARGS  # a trained policy brings its clock to evaluation


def test_clock_counts_the_steps_without_new_floor_and_restarts_on_new_floor():
    env = CoverageEnv(stall_clock=4, **MAPS)
    obs, _ = env.reset(seed=2)
    k = env.obs_layout["clock"][0]
    assert obs[k] == 0.0
    for _ in range(20):  # let the robot settle: a standing robot covers nothing new
        obs = env.step(STAND)[0]
    readings = [env.step(STAND)[0][k] for _ in range(2)]
    assert readings == [1.0, 1.0]  # 22 steps without new floor: saturated at 4
    env._stalled = 0  # as just after a step with new floor
    readings = [env.step(STAND)[0][k] for _ in range(5)]
    assert readings == pytest.approx([0.25, 0.5, 0.75, 1.0, 1.0])
    gains = []
    for _ in range(10):  # full speed ahead into fresh floor: the clock restarts
        before = env.grid.coverage
        obs = env.step(np.ones(2, np.float32))[0]
        gains.append(env.grid.coverage > before)
        assert obs[k] == 0.0 if gains[-1] else obs[k] > 0.0
    assert sum(gains) >= 5


def test_a_clock_policy_brings_its_clock_and_an_older_one_keeps_its_layout(tmp_path):
    old = CheckpointPolicy.load(write_policy(tmp_path / "old.pt", dict(MAPS)))
    assert "clock" not in make_env(old).unwrapped.obs_layout
    policy = CheckpointPolicy.load(write_policy(tmp_path / "clock.pt",
                                                dict(stall_clock=7, **MAPS)))
    env = make_env(policy)
    assert env.unwrapped.config.stall_clock == 7
    assert env.unwrapped.obs_layout["clock"][1] == env.observation_space.shape[0]
    assert rollout(env, policy, seed=0, max_steps=5).qpos.shape[0] == 6


def test_clock_passes_the_gymnasium_checker():
    env = CoverageEnv(stall_clock=3, **MAPS)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


@pytest.mark.parametrize("processes", [1, 2])
def test_vector_env_clock_counts_and_restarts_at_autoreset(processes):
    """A standing robot's episodes end at the stall limit (3); the first observation of the
    next reads 0, and the clock climbs again."""
    venv = CoverageVectorEnv(2, processes=processes, stall_clock=4, stall_limit=3, **MAPS)
    k = CoverageEnv(stall_clock=4, **MAPS).obs_layout["clock"][0]
    venv.reset(seed=5)
    ended, seen = 0, []
    for _ in range(40):
        obs, _, _, truncated, _ = venv.step(np.zeros((2, 2), np.float32))
        seen.append(obs[:, k].copy())
        ended += int(truncated.sum())
    venv.close()
    readings = np.array(seen)
    assert ended >= 4  # stalls ended episodes in both worlds
    assert set(np.round(readings.ravel(), 6)) <= {0.0, 0.25, 0.5, 0.75}  # never past 3
    assert (readings == 0.75).any() and (readings == 0.0).any()


@pytest.mark.parametrize("bad", [0, -3, 2.5])
def test_bad_clock_is_a_clear_error(bad):
    with pytest.raises(ValueError, match=f"stall_clock={bad}"):
        CoverageEnv(stall_clock=bad, **MAPS)
