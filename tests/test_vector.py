"""The native vector env matches single envs and follows Gymnasium 1.x next-step autoreset."""

import gymnasium as gym
import numpy as np

import mjcov
from mjcov.env import CoverageEnv
from mjcov.vector import CoverageVectorEnv


def test_vector_env_equals_single_envs_step_for_step():
    n, steps = 3, 40
    venv = CoverageVectorEnv(n)
    obs, _ = venv.reset(seed=10)
    singles = [CoverageEnv() for _ in range(n)]
    first = [e.reset(seed=10 + i)[0] for i, e in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.stack(first))
    rng = np.random.default_rng(0)
    for _ in range(steps):
        a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        obs, r, te, tr, info = venv.step(a)
        ref = [e.step(a[i]) for i, e in enumerate(singles)]
        np.testing.assert_array_equal(obs, np.stack([x[0] for x in ref]))
        np.testing.assert_array_equal(r, [x[1] for x in ref])
        np.testing.assert_array_equal(info["coverage"], [x[4]["coverage"] for x in ref])
    venv.close()


def test_next_step_autoreset():
    venv = gym.make_vec(mjcov.ENV_ID, num_envs=2, coverage_goal=0.02)
    assert isinstance(venv.unwrapped, CoverageVectorEnv)
    venv.reset(seed=0)
    done_at = None
    for t in range(300):
        obs, r, te, tr, info = venv.step(np.ones((2, 2), np.float32))
        if done_at is not None:
            assert r[done_at] == 0.0 and info["steps"][done_at] == 0
            break
        if te.any():
            done_at = int(np.flatnonzero(te)[0])
    assert done_at is not None
    venv.close()
