"""The clock part of the observation: steps in a row without new coverage."""

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mjcov.config import POLICY_ARGS
from mjcov.env import CoverageEnv
from mjcov.observation import clock_reading
from mjcov.vector import CoverageVectorEnv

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
    env._stalled = 0  # as after a step with new floor, two steps back
    readings = [env.step(STAND)[0][k] for _ in range(5)]
    assert readings == pytest.approx([0.25, 0.5, 0.75, 1.0, 1.0])
    for _ in range(10):  # full speed ahead into fresh floor: the clock restarts
        obs, _, terminated, truncated, info = env.step(np.ones(2, np.float32))
    assert obs[k] < 1.0 and info["coverage"] > 0


def test_clock_passes_the_gymnasium_checker_and_the_vector_env_gives_the_same():
    env = CoverageEnv(stall_clock=3, **MAPS)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
    venv = CoverageVectorEnv(2, processes=1, stall_clock=3, **MAPS)
    singles = [CoverageEnv(stall_clock=3, **MAPS) for _ in range(2)]
    obs, _ = venv.reset(seed=5)
    for i, e in enumerate(singles):
        e.reset(seed=5 + i)
    rng = np.random.default_rng(1)
    for _ in range(30):
        act = rng.uniform(-1, 1, (2, 2)).astype(np.float32) * (rng.random() < 0.5)
        obs = venv.step(act)[0]
        np.testing.assert_array_equal(obs, np.stack([e.step(act[i])[0]
                                                     for i, e in enumerate(singles)]))
        assert venv.single_observation_space.contains(obs[0])
    venv.close()


@pytest.mark.parametrize("bad", [0, -3, 2.5])
def test_bad_clock_is_a_clear_error(bad):
    with pytest.raises(ValueError, match=f"stall_clock={bad}"):
        CoverageEnv(stall_clock=bad, **MAPS)
