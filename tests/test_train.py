"""The trainer: it learns a toy task, handles episode ends right (the CLI: test_train_cli.py)."""

from __future__ import annotations

import os
import signal
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from mjcov import checkpoint
from mjcov.agent import TD3Config
from mjcov.config import EnvConfig
from mjcov.machine import usable_cpus
from mjcov.train import TRAIN_SEEDS, TrainConfig, Trainer, train
from mjcov.trainutil import EVAL_SEED_BASE, ThreadTuner, seeded_rngs, thread_tuner
from toy_envs import QUIET, SMALL, PointGoal


@pytest.mark.parametrize("obs_matmul", ["float32", "bfloat16"])
def test_td3_learns_point_goal(tmp_path: Path, obs_matmul: str) -> None:
    cfg = TrainConfig(total_steps=2000, learning_starts=300, eval_every=2000, eval_episodes=30,
                      buffer_size=2000, out=str(tmp_path), **QUIET)
    td3 = TD3Config(hidden_sizes=(64, 64), obs_matmul=obs_matmul)
    result = train(cfg, td3, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    assert result.best_metrics is not None
    assert result.best_metrics["return"] > -3.0  # zero actions: -10.2; optimal: about -1.7


class Recorder(gym.Env):
    """Obs = (episode, t); ends by termination or truncation in a fixed pattern; records
    every reset seed and step flag, so the trainer's bookkeeping can be checked."""

    observation_space = gym.spaces.Box(-1e6, 1e6, (2,), np.float32)
    action_space = gym.spaces.Box(-2, 2, (1,), np.float32)
    log: list[list] = []

    def __init__(self) -> None:
        self.seeds: list[int | None] = []
        self.flags: list[tuple[bool, bool]] = []
        self.actions: list[float] = []
        self.episode = -1
        Recorder.log.append([self])

    def reset(self, seed: int | None = None,
              options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.seeds.append(seed)
        self.episode, self.t = self.episode + 1, 0
        return np.array([self.episode, 0], np.float32), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self.t += 1
        self.actions.append(float(action[0]))
        terminated = self.episode % 2 == 0 and self.t == 3
        truncated = self.episode % 2 == 1 and self.t == 4
        self.flags.append((terminated, truncated))
        return np.array([self.episode, self.t], np.float32), 1.0, terminated, truncated, {}


def test_episode_ends_seeds_and_action_scaling(tmp_path: Path) -> None:
    Recorder.log.clear()
    cfg = TrainConfig(total_steps=40, learning_starts=100, eval_every=40, eval_episodes=3,
                      eval_max_steps=2, buffer_size=100, out=str(tmp_path), **QUIET)
    trainer = Trainer(cfg, SMALL, EnvConfig(), env_fn=Recorder, log=lambda s: None)
    trainer.run()
    env, eval_env = (entry[0] for entry in Recorder.log)
    buf, n = trainer.replay, len(env.flags)
    assert n == 40 == len(buf)
    np.testing.assert_array_equal(buf.terminated[:n], [float(t) for t, _ in env.flags])
    assert sum(tr for _, tr in env.flags) > 0  # truncations happened, and are not stored as ends
    np.testing.assert_array_equal(buf.next_obs[:n, 1], buf.obs[:n, 1] + 1)  # true final obs kept
    ends = np.flatnonzero([t or tr for t, tr in env.flags])
    assert np.all(buf.obs[ends[:-1] + 1, 1] == 0)  # the trainer reset after every end
    assert all(TRAIN_SEEDS[0] <= s < TRAIN_SEEDS[1] for s in env.seeds)
    assert len(set(env.seeds)) == len(env.seeds)
    assert eval_env.seeds == [EVAL_SEED_BASE + i for i in range(3)]
    np.testing.assert_allclose(buf.action[:n, 0] * 2, env.actions, atol=1e-6)  # [-1,1] -> [-2,2]


def test_n_step_transitions_stay_within_their_episode(tmp_path: Path) -> None:
    cfg = TrainConfig(total_steps=41, learning_starts=20, eval_every=41, eval_episodes=1,
                      eval_max_steps=2, buffer_size=100, out=str(tmp_path), **QUIET)
    td3 = TD3Config(hidden_sizes=(64, 64), gamma=0.5, n_step=3, noise_correlation=0.9)
    trainer = Trainer(cfg, td3, EnvConfig(), env_fn=Recorder, log=lambda s: None)
    trainer.run()
    buf, n = trainer.replay, len(trainer.replay)
    assert n == 38 + 1  # 11 episodes (3, 4, 3, ... steps) end at step 38; of the last
    # one's 3 steps, the first is written once the third arrives, 2 still wait
    obs, nxt, steps = buf.obs[:n], buf.next_obs[:n], buf.steps[:n]
    np.testing.assert_array_equal(nxt[:, 0], obs[:, 0])  # never across an episode's end
    np.testing.assert_array_equal(nxt[:, 1], obs[:, 1] + steps)
    np.testing.assert_allclose(buf.reward[:n], (1 - 0.5 ** steps) / (1 - 0.5))  # reward 1
    assert set(steps.tolist()) == {1.0, 2.0, 3.0}
    ends = obs[:, 0] % 2 == 0  # episodes that terminate at t = 3: every transition ends
    np.testing.assert_array_equal(buf.terminated[:n], ends.astype(np.float32))


def test_keep_checkpoints_keeps_every_evaluation(tmp_path: Path) -> None:
    cfg = TrainConfig(total_steps=30, learning_starts=10, eval_every=10, eval_episodes=1,
                      eval_max_steps=2, buffer_size=100, out=str(tmp_path),
                      keep_checkpoints=True, **QUIET)
    Trainer(cfg, SMALL, EnvConfig(), env_fn=Recorder, log=lambda s: None).run()
    kept = sorted(p.name for p in (tmp_path / "checkpoints").iterdir())
    assert kept == ["step-10.pt", "step-20.pt", "step-30.pt"]
    assert checkpoint.load(tmp_path / "checkpoints" / "step-20.pt")["counters"]["step"] == 20
    clocks = [checkpoint.load(tmp_path / "checkpoints" / k)["counters"]["elapsed"] for k in kept]
    assert 0.0 < clocks[0] < clocks[1] < clocks[2]  # each keeps the run's clock at its step
    default = TrainConfig(total_steps=10, learning_starts=5, eval_every=10, eval_episodes=1,
                          eval_max_steps=2, buffer_size=100, out=str(tmp_path / "d"), **QUIET)
    Trainer(default, SMALL, EnvConfig(), env_fn=Recorder, log=lambda s: None).run()
    assert not (tmp_path / "d" / "checkpoints").exists()


def _signalled_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, total: int,
                   method: str, at_step: int) -> tuple[Any, Trainer]:
    """A run of ``total`` steps (evaluated every 10) that gets SIGTERM in its ``method``
    call made at ``at_step``."""
    cfg = TrainConfig(total_steps=total, learning_starts=10, eval_every=10, eval_episodes=1,
                      eval_max_steps=2, buffer_size=100, out=str(tmp_path), **QUIET)
    trainer = Trainer(cfg, SMALL, EnvConfig(), env_fn=Recorder, log=lambda s: None)
    original = getattr(trainer, method)

    def signalled(*args: Any) -> Any:
        if trainer.step == at_step:
            os.kill(os.getpid(), signal.SIGTERM)
        return original(*args)

    monkeypatch.setattr(trainer, method, signalled)
    return trainer.run(), trainer


def test_a_signal_in_the_last_evaluation_cuts_nothing_short(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # SIGTERM arrives while the step-20 evaluation runs
    result, trainer = _signalled_run(tmp_path, monkeypatch, 20, "_evaluate", 20)
    assert result.step == 20 and result.interrupted is None  # complete: mjcov-train exits 0
    assert [row["step"] for row in trainer.metrics.rows] == [10, 20]


def test_a_signal_in_the_last_step_still_gets_the_final_evaluation(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # SIGTERM arrives while the 25th and last step is collected
    result, trainer = _signalled_run(tmp_path, monkeypatch, 25, "_collect", 24)
    assert result.step == 25 and result.interrupted is None
    assert [row["step"] for row in trainer.metrics.rows] == [10, 20, 25]  # not lost


class Stuck(Recorder):
    """A Recorder whose info reports coverage that grows only in the first two steps."""

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, _ = super().reset(seed=seed)
        return obs, {"coverage": 0.0}

    def step(self, action: np.ndarray):
        obs, reward, _, _, _ = super().step(action)
        return obs, reward, False, self.t >= 30, {"coverage": min(self.t, 2) / 10}


def test_stuck_bursts_replace_the_policy_when_coverage_stalls(tmp_path: Path) -> None:
    Recorder.log.clear()
    cfg = TrainConfig(total_steps=30, learning_starts=0, eval_every=30, eval_episodes=1,
                      eval_max_steps=2, buffer_size=100, out=str(tmp_path), **QUIET)
    td3 = TD3Config(hidden_sizes=(64, 64), exploration_noise=0.0, stuck_steps=5, burst_steps=4)
    trainer = Trainer(cfg, td3, EnvConfig(), env_fn=Stuck, log=lambda s: None)
    trainer.run()
    acts = trainer.replay.action[:30, 0]
    # no progress after the second step: the 5th stalled step starts a burst (action 7),
    # held 4 steps; the burst's own steps count, so every 5 steps a new one (12, 17, ...)
    held = [i for i in range(1, 30) if acts[i] == acts[i - 1]]
    assert held == [8, 9, 10, 13, 14, 15, 18, 19, 20, 23, 24, 25, 28, 29], held
    assert len({acts[7], acts[12], acts[17], acts[22], acts[27]}) == 5  # new each time
    with pytest.raises(ValueError, match="stuck_steps=5 needs an env whose info"):
        Trainer(cfg, td3, EnvConfig(), env_fn=Recorder, log=lambda s: None)  # at construction


@pytest.mark.parametrize("utd", [0.25, 1.0, 2.0])
def test_utd_ratio_sets_the_number_of_updates(tmp_path: Path, utd: float) -> None:
    cfg = TrainConfig(total_steps=60, learning_starts=20, utd_ratio=utd, eval_every=60,
                      eval_episodes=1, eval_max_steps=2, buffer_size=100, out=str(tmp_path),
                      **QUIET)
    trainer = Trainer(cfg, SMALL, EnvConfig(), env_fn=Recorder, log=lambda s: None)
    trainer.run()
    assert trainer.updates == int((60 - 20) * utd) + 1  # steps 20..60 inclusive learn


def test_thread_tuner_keeps_the_faster_setting_and_follows_load_changes() -> None:
    import torch

    before = torch.get_num_threads()
    try:
        tuner = ThreadTuner(2, period=100, window=5)
        speed = {2: 0.01, 1: 0.02}  # idle: 2 threads faster
        for _ in range(60):
            tuner.record(speed[tuner.threads])
        assert tuner.best == 2 and tuner.threads == 2 and set(tuner.cost) == {1, 2}
        speed = {2: 0.5, 1: 0.02}  # another process takes a core: 2 threads collapse
        for _ in range(10):
            tuner.record(speed[tuner.threads])
        assert tuner.best == 1 and torch.get_num_threads() == 1
        for _ in range(300):
            tuner.record(speed[tuner.threads])  # probes of 2 threads end after one update
        assert tuner.best == 1
        speed = {2: 0.01, 1: 0.02}  # idle again: the next probe moves back
        for _ in range(120):
            tuner.record(speed[tuner.threads])
        assert tuner.best == 2
    finally:
        torch.set_num_threads(before)


def test_thread_tuner_fixes_a_given_thread_count_and_tunes_only_when_asked_to() -> None:
    import torch

    before = torch.get_num_threads()
    try:
        assert thread_tuner(1, torch.device("cpu")) is None and torch.get_num_threads() == 1
        assert thread_tuner(0, torch.device("cuda")) is None  # a GPU: all cores, no tuning
        assert torch.get_num_threads() == usable_cpus()
        tuner = thread_tuner(0, torch.device("cpu"))  # 0: tune, starting on one thread
        assert isinstance(tuner, ThreadTuner) and tuner.threads == 1
    finally:
        torch.set_num_threads(before)


def test_seeded_rngs_give_the_same_streams_for_a_seed_and_two_different_ones() -> None:
    import random

    import torch

    a, a_seeds = seeded_rngs(7)
    first = (a.random(3), a_seeds.random(3), torch.rand(3), random.random())
    b, b_seeds = seeded_rngs(7)
    again = (b.random(3), b_seeds.random(3), torch.rand(3), random.random())
    for x, y in zip(first, again):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    torch.manual_seed(7)
    random.seed(7)  # the streams every earlier run drew (so they reproduce as they were)
    earlier = (np.random.default_rng(7).random(3), np.random.default_rng([7, 1]).random(3),
               torch.rand(3), random.random())
    for x, y in zip(first, earlier):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    assert not np.array_equal(first[0], first[1])  # exploration and map seeds differ
    c, _ = seeded_rngs(8)
    assert not np.array_equal(c.random(3), first[0])
