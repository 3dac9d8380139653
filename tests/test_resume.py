"""Resuming a run: bit-identical continuations, changed settings, and the run's history."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch

from mjcov import checkpoint, resume as resuming
from mjcov.agent import TD3Config
from mjcov.config import EnvConfig
from mjcov.machine import describe_machine
from mjcov.resume import (describe_changes, extend_history, learner_changes, resumed_schedule,
                          setting_changes, unrecorded_segment)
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


def _small_run(out: Path, steps: int, **over: object) -> TrainConfig:
    """A short quiet run of the toy task, evaluated every 100 steps."""
    return TrainConfig(**(dict(total_steps=steps, learning_starts=50, eval_every=100,
                               eval_episodes=1, buffer_size=500, out=str(out)) | QUIET | over))


def _resuming(tmp_path: Path, steps: int, **over: object) -> TrainConfig:
    """A run in tmp_path: fresh up to step 100, then resumed from its latest.pt."""
    return _small_run(tmp_path, steps, resume=str(tmp_path / LATEST) if steps > 100 else None,
                      **over)


class _Killed(Exception):
    """Stands for a kill that gives the run no chance to save at exit."""


def test_a_run_killed_outright_resumes_with_its_last_saved_buffer(tmp_path: Path) -> None:
    """latest.pt names the replay buffer saved every replay_every steps: a run that dies
    without exiting resumes with that older buffer, not an empty one."""
    def killed_at_400(replay_every: int) -> tuple[Trainer, str]:
        out = tmp_path / str(replay_every)
        cfg = _small_run(out, 500, save_replay=True, replay_every=replay_every)
        trainer = Trainer(cfg, SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
        evaluate = trainer.evaluator

        def dies_at_400(act: object) -> dict:
            if trainer.step >= 400:
                raise _Killed
            return evaluate(act)
        dies_at_400.env = evaluate.env  # type: ignore[attr-defined]  # run() closes it
        trainer.evaluator = dies_at_400  # type: ignore[assignment]
        with pytest.raises(_Killed):
            trainer.run()
        lines: list[str] = []
        resumed = Trainer(_small_run(out, 600, resume=str(out / LATEST)), SMALL, EnvConfig(),
                          env_fn=PointGoal, log=lines.append)
        assert resumed.step == 300  # latest.pt of the last evaluation before the kill
        return resumed, next(s for s in lines if s.startswith("resumed"))

    every_200, said = killed_at_400(200)  # the buffer saved at step 200, with latest.pt then
    assert len(every_200.replay) == 200 and every_200.replay_step == 200
    assert "saved 100 steps before the checkpoint" in said
    at_exit_only, said = killed_at_400(0)
    assert len(at_exit_only.replay) == 0 and at_exit_only.replay_step is None
    assert "not restored (none was saved" in said


def test_a_kill_between_the_buffer_and_latest_pt_keeps_the_named_buffer(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The buffer is saved under its step before latest.pt names it, and the file the old
    latest.pt names is removed only after: a kill in between resumes with that file."""
    cfg = _small_run(tmp_path, 500, save_replay=True, replay_every=200)
    trainer = Trainer(cfg, SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    save = trainer._save

    def dies_writing_latest_at_400(path: Path, *args: object) -> Path:
        if path.name == LATEST and trainer.step >= 400:
            raise _Killed
        return save(path, *args)  # type: ignore[arg-type]
    monkeypatch.setattr(trainer, "_save", dies_writing_latest_at_400)
    with pytest.raises(_Killed):
        trainer.run()
    assert sorted(f.name for f in tmp_path.glob("replay*")) == ["replay-200.npz",
                                                                 "replay-400.npz"]
    resumed = Trainer(_small_run(tmp_path, 600, resume=str(tmp_path / LATEST),
                                 save_replay=True, replay_every=200),
                      SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    assert resumed.step == 300 and len(resumed.replay) == 200
    assert (resumed.replay_step, resumed.replay_file) == (200, "replay-200.npz")
    lines: list[str] = []
    resumed.log = lines.append
    resumed.run()  # its evaluations save the buffer anew and leave only the file named
    assert [f.name for f in tmp_path.glob("replay*")] == ["replay-600.npz"]
    saves = [s for s in lines if s.startswith("saving the replay buffer")]
    assert saves == ["saving the replay buffer (300 transitions) as replay-400.npz",
                     "saving the replay buffer (500 transitions) as replay-600.npz"]  # once
    assert checkpoint.load(tmp_path / LATEST)["replay_file"] == "replay-600.npz"


def test_change_task_resumes_with_a_new_task_and_a_fresh_best(tmp_path: Path) -> None:
    def cfg(steps: int, **over: object) -> TrainConfig:
        return _small_run(tmp_path, steps, save_replay=True, **over)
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
        return _resuming(tmp_path, steps)
    train(cfg(100), SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    ck = checkpoint.load(tmp_path / LATEST)
    del ck["env_kwargs"]["open_map"]
    checkpoint.save(tmp_path / LATEST, ck)
    with pytest.raises(checkpoint.CheckpointError, match="open_map=False in the checkpoint"):
        Trainer(cfg(200), SMALL, EnvConfig(open_map=True), env_fn=PointGoal,
                log=lambda s: None)
    train(cfg(200), SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    assert checkpoint.load(tmp_path / LATEST)["counters"]["step"] == 200


def test_resume_of_a_checkpoint_older_than_a_network_setting(tmp_path: Path) -> None:
    """A checkpoint written before critic_layer_norm existed ran without it; asking for it
    on resume is a one-line refusal, not a state-dict traceback."""
    train(_resuming(tmp_path, 100), SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    ck = checkpoint.load(tmp_path / LATEST)
    del ck["td3_config"]["critic_layer_norm"]
    checkpoint.save(tmp_path / LATEST, ck)
    normed = dataclasses.replace(SMALL, critic_layer_norm=True)
    with pytest.raises(checkpoint.CheckpointError,
                       match="critic_layer_norm=False in the checkpoint, True here"):
        Trainer(_resuming(tmp_path, 200), normed, EnvConfig(), env_fn=PointGoal,
                log=lambda s: None)
    train(_resuming(tmp_path, 200), SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    assert checkpoint.load(tmp_path / LATEST)["counters"]["step"] == 200


def test_a_resumed_run_records_where_and_with_what_each_part_trained(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The history in config.json and the checkpoint: each part's first step, machine,
    mujoco and torch versions, device, matmul dtype and changed settings (a resume may
    change gamma, e.g.)."""
    def cfg(steps: int, **over: object) -> TrainConfig:
        return _resuming(tmp_path, steps, **over)

    def parts() -> list[tuple[int, str, dict]]:
        return [(h["from_step"], h["machine"], h["changed"])
                for h in checkpoint.load(tmp_path / LATEST)["history"]]
    here, g995 = describe_machine(), TD3Config(hidden_sizes=(64, 64), gamma=0.995)
    train(cfg(100), SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    assert parts() == [(0, here, {})]
    first = checkpoint.load(tmp_path / LATEST)["history"][0]
    assert (first["device"], first["obs_matmul_dtype"]) == ("cpu", "torch.float32")
    assert (first["mujoco_version"], first["torch_version"]) == (mujoco.__version__,
                                                                 str(torch.__version__))
    monkeypatch.setattr(resuming, "describe_machine", lambda: "another CPU")
    lines: list[str] = []
    train(cfg(200, change_task=True), g995, EnvConfig(time_limit_factor=2.0),
          env_fn=PointGoal, log=lines.append)
    assert "the learner's settings changed on resume: gamma 0.99 -> 0.995" in lines
    changed = {"gamma": [0.99, 0.995], "time_limit_factor": [3.0, 2.0]}
    assert parts() == [(0, here, {}), (100, "another CPU", changed)]
    history = json.loads((tmp_path / "config.json").read_text())["history"]
    assert [(h["from_step"], h["machine"], h["changed"]) for h in history] == parts()
    train(cfg(300, utd_ratio=0.5), g995, EnvConfig(time_limit_factor=2.0), env_fn=PointGoal,
          log=lines.append)
    assert "the training options changed on resume: utd_ratio 1.0 -> 0.5" in lines
    utd = {"utd_ratio": [1.0, 0.5]}
    assert parts() == [(0, here, {}), (100, "another CPU", changed), (200, "another CPU", utd)]
    ck = checkpoint.load(tmp_path / LATEST)
    del ck["history"]  # a checkpoint from before the history was kept
    checkpoint.save(tmp_path / LATEST, ck)
    train(cfg(400, utd_ratio=0.5), g995, EnvConfig(time_limit_factor=2.0), env_fn=PointGoal,
          log=lambda s: None)
    old = checkpoint.load(tmp_path / LATEST)["history"]
    assert old[0] == unrecorded_segment() and len(old) == 2
    assert old[0].keys() == old[1].keys() and (old[1]["from_step"], old[1]["changed"]) == (
        300, {})
    ck = checkpoint.load(tmp_path / LATEST)  # a field removed since, one added since
    ck["td3_config"]["retired_option"] = 1
    del ck["td3_config"]["n_step"]
    checkpoint.save(tmp_path / LATEST, ck)
    lines.clear()
    train(cfg(500, utd_ratio=0.5), g995, EnvConfig(time_limit_factor=2.0), env_fn=PointGoal,
          log=lines.append)
    assert checkpoint.load(tmp_path / LATEST)["history"][-1]["changed"] == {}
    assert not [line for line in lines if "settings changed" in line]


def test_history_of_resumes_that_trained_no_steps() -> None:
    """A part that trained no steps (resumed, then stopped at once) gives way to the next,
    which keeps its changes; changes that cancel out vanish."""
    def part(step: int, changed: dict) -> dict:
        return {"from_step": step, "machine": "m", "changed": changed}
    history = [part(0, {}), part(100, {"gamma": [0.99, 0.995]})]
    assert extend_history(history, part(200, {"tau": [0.005, 0.01]})) == [
        *history, part(200, {"tau": [0.005, 0.01]})]
    assert extend_history(history, part(100, {"tau": [0.005, 0.01]})) == [
        part(0, {}), part(100, {"gamma": [0.99, 0.995], "tau": [0.005, 0.01]})]
    assert extend_history(history, part(100, {"gamma": [0.995, 0.99]})) == [
        part(0, {}), part(100, {})]
    assert extend_history(history, part(100, {"gamma": [0.995, 0.9]})) == [
        part(0, {}), part(100, {"gamma": [0.99, 0.9]})]
    assert extend_history(None, part(50, {})) == [
        unrecorded_segment(), part(50, {})]


def test_setting_changes_compare_tuples_and_lists_alike() -> None:
    assert setting_changes({"a": (1, 2), "b": 1}, {"a": [1, 2], "b": 2, "c": 3}) == {
        "b": [1, 2], "c": [None, 3]}
    assert describe_changes({"b": [1, 2]}) == "b 1 -> 2"


def test_learner_changes_read_a_missing_field_at_its_default_and_drop_a_removed_one() -> None:
    """A TD3Config field the checkpoint lacks (added since) ran at its default there; a
    saved field TD3Config no longer has is no change."""
    saved = {k: v for k, v in dataclasses.asdict(TD3Config()).items() if k != "noise_clip"}
    saved |= {"gamma": 0.995, "retired_option": 7}
    assert learner_changes(saved, TD3Config(tau=0.01)) == {
        "gamma": [0.995, 0.99], "tau": [0.005, 0.01]}
    assert learner_changes(saved, TD3Config(gamma=0.995, noise_clip=0.3)) == {
        "noise_clip": [0.5, 0.3]}


def test_only_latest_resumes_in_place_and_a_policy_only_checkpoint_not_at_all(
        tmp_path: Path) -> None:
    """Continuing best.pt or checkpoints/step-<N>.pt in its run's folder would write over
    that run's later latest.pt and metrics: they need an explicit out."""
    cfg = _small_run(tmp_path / "run", 100, keep_checkpoints=True)
    train(cfg, SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    kept = tmp_path / "run" / "checkpoints" / "step-100.pt"
    again = dataclasses.replace(cfg, total_steps=200, resume=str(kept), out=None)
    for other in (kept, tmp_path / "run" / "best.pt"):
        with pytest.raises(ValueError, match="without --out a run continues only from its "
                                             "folder's latest.pt; give --out DIR"):
            Trainer(dataclasses.replace(again, resume=str(other)), SMALL, EnvConfig(),
                    env_fn=PointGoal, log=lambda s: None)
    slim = checkpoint.load(kept)  # what scripts/export_policy.py keeps: the actor
    slim["networks"], slim["optimisers"] = {"actor": slim["networks"]["actor"]}, {}
    checkpoint.save(tmp_path / "slim.pt", slim)
    with pytest.raises(checkpoint.CheckpointError, match="cannot resume a policy-only"):
        Trainer(dataclasses.replace(again, resume=str(tmp_path / "slim.pt"),
                                    out=str(tmp_path / "x")), SMALL,
                EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    train(dataclasses.replace(again, out=str(tmp_path / "on")), SMALL, EnvConfig(),
          env_fn=PointGoal, log=lambda s: None)
    assert checkpoint.load(tmp_path / "on" / LATEST)["counters"]["step"] == 200
    assert checkpoint.load(tmp_path / "run" / LATEST)["counters"]["step"] == 100


def test_new_evaluation_settings_on_resume_start_best_afresh(tmp_path: Path) -> None:
    """best.pt ranks evaluations of one kind: an unbeatable best from before survives a
    plain resume, not one that changes how the evaluations are run."""
    train(_resuming(tmp_path, 100), SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    ck = checkpoint.load(tmp_path / LATEST)
    ck["best"] = {"step": 100, "coverage": 2.0, "path_length": 0.0, "return": 1e9}
    checkpoint.save(tmp_path / LATEST, ck)
    train(_resuming(tmp_path, 200), SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    assert checkpoint.load(tmp_path / LATEST)["best"]["step"] == 100
    lines: list[str] = []
    train(_resuming(tmp_path, 300, eval_episodes=2), SMALL, EnvConfig(), env_fn=PointGoal,
          log=lines.append)
    assert checkpoint.load(tmp_path / LATEST)["best"]["step"] == 300
    assert "the training options changed on resume: eval_episodes 1 -> 2" in lines


def test_a_resume_through_the_api_keeps_the_runs_seed(tmp_path: Path) -> None:
    """The CLI refuses a --seed that differs on resume; the Python API says it does nothing
    and records the seed the run really continues with."""
    train(_small_run(tmp_path, 100, seed=2), SMALL, EnvConfig(), env_fn=PointGoal,
          log=lambda s: None)
    said: list[str] = []
    trainer = Trainer(_resuming(tmp_path, 200), SMALL, EnvConfig(), env_fn=PointGoal,
                      log=said.append)  # seed 0, the default
    assert "seed=0 does nothing on resume: the run continues with the RNG states of its seed, 2" \
        in said
    assert trainer.cfg.seed == 2
    trainer.run()
    assert json.loads((tmp_path / "config.json").read_text())["train"]["seed"] == 2
    assert checkpoint.load(tmp_path / LATEST)["train_config"]["seed"] == 2


def test_resumed_schedule_on_hand_written_counters() -> None:
    """The update schedule (origin, base) a resume goes on with: the saved one, or a
    fresh one where learning resumes when the schedule's options change or the replay
    buffer must refill."""
    ckpt = {"counters": {"step": 425_000, "updates": 105_001, "schedule": [5000, 0]},
            "train_config": {"learning_starts": 5000}}
    assert resumed_schedule(ckpt, {}, 5000, 0) == ((5000, 0), False)
    assert resumed_schedule(ckpt, {"tau": [0.005, 0.01]}, 5000, 0) == ((5000, 0), False)
    assert resumed_schedule(ckpt, {"utd_ratio": [0.25, 1.0]}, 5000, 0) == (
        (425_000, 105_001), True)
    assert resumed_schedule(ckpt, {}, 5000, 5000) == ((430_000, 105_001), True)
    assert resumed_schedule(ckpt, {"learning_starts": [5000, 500_000]}, 500_000, 0) == (
        (500_000, 105_001), True)
    old = {"counters": {"step": 425_000, "updates": 105_001},  # before schedules were saved
           "train_config": {"learning_starts": 2000}}
    assert resumed_schedule(old, {}, 2000, 0) == ((2000, 0), False)
    assert resumed_schedule({"counters": old["counters"]}, {}, 0, 0) == ((1, 0), False)


def test_a_resume_that_changes_the_update_ratio_applies_it_from_there_on(
        tmp_path: Path) -> None:
    """utd_ratio changed on resume: the next steps get the new ratio (not the updates the
    new ratio would have owed since step 0), and a later resume keeps that schedule; a
    resume without the replay buffer waits for it to refill, then updates at the ratio
    instead of catching up in one burst."""
    def run(steps: int, utd: float, resume: bool, name: str = "a", **over: object) -> int:
        cfg = _small_run(tmp_path / name, steps, learning_starts=20, utd_ratio=utd,
                         resume=str(tmp_path / name / LATEST) if resume else None, **over)
        trainer = Trainer(cfg, SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
        trainer.run()
        return trainer.updates

    assert run(60, 1.0, False, save_replay=True) == 41  # steps 20..60
    assert run(100, 0.5, True, save_replay=True) == 41 + 20 + 1  # the old rule: 41, none
    assert run(140, 0.5, True) == 41 + int(80 * 0.5) + 1
    assert run(60, 1.0, False, "b") == 41  # no replay saved
    assert run(100, 1.0, True, "b") == 41 + 20 + 1  # refills 20 steps; the old rule: 81


def test_a_resume_trains_on_at_its_own_learning_rates(tmp_path: Path) -> None:
    """--actor-lr on resume applies from there on; the critic keeps the saved run's rate."""
    train(_small_run(tmp_path, 100), SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    slower = dataclasses.replace(SMALL, actor_lr=SMALL.actor_lr / 10)
    resumed = Trainer(_resuming(tmp_path, 200), slower, EnvConfig(), env_fn=PointGoal,
                      log=lambda s: None)
    assert [g["lr"] for g in resumed.opts.actor.param_groups] == [SMALL.actor_lr / 10]
    assert [g["lr"] for g in resumed.opts.critic.param_groups] == [SMALL.critic_lr]
    assert resumed.step == 100 and resumed.opts.actor.state_dict()["state"]  # Adam's moments
