"""The native vector env matches single envs and follows Gymnasium 1.x next-step autoreset."""

import gymnasium as gym
import numpy as np
import pytest

import mjcov
from mjcov.env import CoverageEnv
from mjcov.vector import CoverageVectorEnv


@pytest.mark.parametrize("processes", [1, 2])
def test_vector_env_equals_single_envs_step_for_step(processes):
    n, steps = 3, 40
    venv = CoverageVectorEnv(n, processes=processes)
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


def test_batched_infos_match_gymnasiums_add_info():
    venv = CoverageVectorEnv(3, processes=2, coverage_goal=0.02)
    got = [venv.reset(seed=3)[1]]
    singles = [CoverageEnv(coverage_goal=0.02) for _ in range(3)]
    infos = [[e.reset(seed=3 + i)[1] for i, e in enumerate(singles)]]
    done, mixed = [False] * 3, False
    for _ in range(60):  # long enough for episode ends: reset and step infos mixed
        got.append(venv.step(np.ones((3, 2), np.float32))[4])
        row = []
        for i, env in enumerate(singles):  # next-step autoreset, by hand
            if done[i]:
                row.append(env.reset()[1])
                done[i], mixed = False, True
            else:
                _, _, te, tr, info = env.step(np.ones(2, np.float32))
                row.append(info)
                done[i] = te or tr
        infos.append(row)
    assert mixed
    for batch, row in zip(got, infos):
        want: dict = {}
        for i, info in enumerate(row):
            want = venv._add_info(want, info, i)
        assert batch.keys() == want.keys()
        for key in want:
            np.testing.assert_array_equal(batch[key], want[key])
            assert batch[key].dtype == want[key].dtype, key
    venv.close()


def test_bad_arguments_fail_in_the_calling_process():
    with pytest.raises(ValueError, match="processes"):
        CoverageVectorEnv(2, processes=3)
    with pytest.raises(ValueError, match="grid_size"):
        CoverageVectorEnv(2, processes=2, grid_size=1)


def test_a_worker_error_is_raised_with_its_message_and_close_still_works():
    venv = CoverageVectorEnv(2, processes=2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="actions must have shape"):
        venv.step(np.zeros((3, 2), np.float32))
    bad = np.zeros((2, 2), np.float32)
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match=r"actions\[1\]=\[nan, 0.0\] must be finite"):
        venv.step(bad)
    _, _, _, _, info = venv.step(np.zeros((2, 2), np.float32))
    assert info["steps"].tolist() == [1, 1]  # no world stepped alone on the bad action
    venv.unwrapped.remotes[0].send("no such command")  # the worker fails: raised here
    with pytest.raises(RuntimeError, match="unknown command") as err:
        venv.unwrapped.remotes[0].receive()
    assert "worker process" in err.value.__notes__[0]
    proc = venv.unwrapped.remotes[0].proc
    venv.close()
    assert not proc.is_alive()


@pytest.mark.parametrize("processes", [None, 2])
def test_render_returns_every_worlds_frame(processes):
    from mjcov.env import CoverageEnv as Single

    probe = Single(render_mode="rgb_array", width=16, height=16)
    probe.reset(seed=0)
    probe.render()  # this process has a GL context now: workers must still render
    venv = gym.make_vec(mjcov.ENV_ID, num_envs=2, render_mode="rgb_array", width=32,
                        height=32, processes=processes)
    venv.reset(seed=0)
    frames = venv.render()
    assert len(frames) == 2 and all(f.shape == (32, 32, 3) for f in frames)
    assert not np.array_equal(frames[0], frames[1])  # two different worlds
    assert len(venv.unwrapped.remotes) == (0 if processes is None else 1)
    venv.close()
    probe.close()


def test_worker_ends_when_its_parent_is_gone():
    import subprocess
    import sys

    code = ("import os, numpy as np, mjcov.vector as v\n"
            "e = v.CoverageVectorEnv(2, processes=2); e.reset(seed=0)\n"
            "print(e.remotes[0].proc.pid, flush=True)\n"
            "os._exit(0)\n")  # no close(): the worker must notice and end by itself
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    pid = int(out.stdout.split()[0])
    import os
    import time

    for _ in range(100):
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        raise AssertionError(f"worker {pid} still running after its parent exited")
    assert "Traceback" not in out.stderr


def test_a_dead_worker_is_an_error_not_a_hang():
    import os
    import signal
    import time

    venv = CoverageVectorEnv(2, processes=2)
    venv.reset(seed=0)
    os.kill(venv.remotes[0].proc.pid, signal.SIGKILL)
    venv.remotes[0].proc.join(timeout=5)
    t = time.monotonic()
    with pytest.raises(RuntimeError, match="worker process died"):
        venv.step(np.zeros((2, 2), np.float32))
    assert time.monotonic() - t < 5.0
    venv.close()
