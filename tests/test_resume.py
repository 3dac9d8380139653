"""Resuming a run: bit-identical continuations, changed settings, and the run's history."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mjcov import checkpoint
from mjcov.agent import TD3Config
from mjcov.config import EnvConfig
from mjcov.machine import describe_machine
from mjcov.train import LATEST, TrainConfig, Trainer, train
from toy_envs import QUIET, SMALL, PointGoal


def _weights(path: Path) -> dict[str, np.ndarray]:
    nets = checkpoint.load(path)["networks"]
    return {f"{n}.{k}": v.numpy() for n, state in nets.items() for k, v in state.items()}


def _assert_same_weights(a: Path, b: Path) -> None:
    wa, wb = _weights(a), _weights(b)
    assert wa.keys() == wb.keys()
    for key in wa:
        np.testing.assert_array_equal(wa[key], wb[key], err_msg=key)


def test_same_seed_same_weights_and_resume_is_deterministic(tmp_path: Path) -> None:
    """A run's weights depend only on its seed, and so do a resumed run's: the two-command
    recipe of scripts/train_reference.sh (train, then --resume) is reproducible."""
    def run(name: str, steps: int, resume: Path | None = None, seed: int = 0) -> Path:
        cfg = TrainConfig(total_steps=steps, learning_starts=100, eval_every=steps,
                          eval_episodes=2, buffer_size=1000, out=str(tmp_path / name),
                          seed=seed, resume=str(resume) if resume else None,
                          **(QUIET | {"save_replay": True}))
        train(cfg, SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
        return tmp_path / name / LATEST

    first = run("a", 300)
    _assert_same_weights(first, run("b", 300))
    with pytest.raises(AssertionError):
        _assert_same_weights(first, run("other-seed", 300, seed=1))  # the check can fail
    _assert_same_weights(run("c", 500, resume=first), run("d", 500, resume=first))
    assert checkpoint.load(tmp_path / "c" / LATEST)["counters"]["step"] == 500


def test_change_task_resumes_with_a_new_task_and_a_fresh_best(tmp_path: Path) -> None:
    def cfg(steps: int, **over: object) -> TrainConfig:
        return TrainConfig(total_steps=steps, learning_starts=50, eval_every=100,
                           eval_episodes=1, buffer_size=500, out=str(tmp_path),
                           **(QUIET | {"save_replay": True} | over))
    train(cfg(100), SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    ck = checkpoint.load(tmp_path / LATEST)
    ck["best"] = {"step": 0, "coverage": 2.0, "path_length": 0.0, "return": 0.0}  # unbeatable
    checkpoint.save(tmp_path / LATEST, ck)
    new_task = EnvConfig.from_kwargs(time_limit_factor=2.0)
    with pytest.raises(checkpoint.CheckpointError, match="time_limit_factor=3.0"):
        Trainer(cfg(200, resume=str(tmp_path / LATEST)), SMALL, new_task, env_fn=PointGoal,
                log=lambda s: None)
    lines: list[str] = []
    result = train(cfg(200, resume=str(tmp_path / LATEST), change_task=True), SMALL,
                   new_task, env_fn=PointGoal, log=lines.append)
    assert "the task changed on resume: time_limit_factor 3.0 -> 2.0" in lines
    assert result.best_metrics is not None and result.best_metrics["step"] == 200


def test_resume_of_a_checkpoint_older_than_an_env_argument(tmp_path: Path) -> None:
    """A checkpoint written before an env argument existed (open_map) ran with its default."""
    def cfg(steps: int) -> TrainConfig:
        return TrainConfig(total_steps=steps, learning_starts=50, eval_every=100,
                           eval_episodes=1, buffer_size=500, out=str(tmp_path),
                           resume=str(tmp_path / LATEST) if steps > 100 else None, **QUIET)
    train(cfg(100), SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    ck = checkpoint.load(tmp_path / LATEST)
    del ck["env_kwargs"]["open_map"]
    checkpoint.save(tmp_path / LATEST, ck)
    with pytest.raises(checkpoint.CheckpointError, match="open_map=False in the checkpoint"):
        Trainer(cfg(200), SMALL, EnvConfig(open_map=True), env_fn=PointGoal,
                log=lambda s: None)
    train(cfg(200), SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    assert checkpoint.load(tmp_path / LATEST)["counters"]["step"] == 200


def test_a_resumed_run_records_where_and_with_what_each_part_trained(tmp_path: Path) -> None:
    """The history in config.json and the checkpoint: each part's first step, machine and
    changed settings (a resume may change the learner's settings, e.g. gamma)."""
    def cfg(steps: int, **over: object) -> TrainConfig:
        return TrainConfig(total_steps=steps, learning_starts=50, eval_every=100,
                           eval_episodes=1, buffer_size=500, out=str(tmp_path),
                           resume=str(tmp_path / LATEST) if steps > 100 else None,
                           **(QUIET | over))
    here = describe_machine()
    train(cfg(100), SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    assert [(h["from_step"], h["machine"], h["changed"])
            for h in checkpoint.load(tmp_path / LATEST)["history"]] == [(0, here, {})]
    lines: list[str] = []
    train(cfg(200, change_task=True), TD3Config(hidden_sizes=(64, 64), gamma=0.995),
          EnvConfig(time_limit_factor=2.0), env_fn=PointGoal, log=lines.append)
    assert "the learner's settings changed on resume: gamma 0.99 -> 0.995" in lines
    changed = {"gamma": [0.99, 0.995], "time_limit_factor": [3.0, 2.0]}
    history = [(h["from_step"], h["machine"], h["changed"])
               for h in json.loads((tmp_path / "config.json").read_text())["history"]]
    assert history == [(0, here, {}), (100, here, changed)]
    ck = checkpoint.load(tmp_path / LATEST)
    assert ck["history"][1]["changed"] == changed
    del ck["history"]  # a checkpoint from before the history was kept
    checkpoint.save(tmp_path / LATEST, ck)
    train(cfg(300), TD3Config(hidden_sizes=(64, 64), gamma=0.995),
          EnvConfig(time_limit_factor=2.0), env_fn=PointGoal, log=lambda s: None)
    history = checkpoint.load(tmp_path / LATEST)["history"]
    assert [(h["from_step"], h["machine"]) for h in history] == [(0, "unrecorded"), (200, here)]
    assert history[1]["changed"] == {}
