"""Checkpoints: atomic save, weights-only load, one-line errors, compatibility checks."""

from __future__ import annotations

import os
import pickle
import random
from pathlib import Path

import numpy as np
import pytest
import torch

from mjcov import checkpoint
from mjcov.checkpoint import CheckpointError

ENV_KW = {"grid_size": 40, "map_scales": [1, 2, 4, 8]}


def payload(**over: object) -> dict:
    g = np.random.default_rng(5)
    base = {key: None for key in checkpoint.REQUIRED_KEYS}
    base |= {"mjcov_version": "0.1.0", "env_id": "MjCoverage-v0", "env_kwargs": dict(ENV_KW),
             "obs_dim": 10, "act_dim": 2, "obs_layout": {"ranges": (0, 10, (10,))},
             "td3_config": {"algo": "td3", "hidden_sizes": (64, 64)},
             "networks": {"actor": torch.nn.Linear(3, 2).state_dict()}, "optimisers": {},
             "counters": {"step": 7},
             "rng": {"numpy": g.bit_generator.state, "python": random.getstate(),
                     "torch": torch.get_rng_state()}}
    return base | over


def test_round_trip(tmp_path: Path) -> None:
    p = checkpoint.save(tmp_path / "a" / "latest.pt", payload())
    ck = checkpoint.load(p)
    assert ck["format"] == checkpoint.FORMAT and ck["format_version"] == checkpoint.FORMAT_VERSION
    assert ck["counters"] == {"step": 7} and ck["obs_layout"] == {"ranges": (0, 10, (10,))}
    g = np.random.default_rng()
    g.bit_generator.state = ck["rng"]["numpy"]
    assert g.integers(1 << 62) == np.random.default_rng(5).integers(1 << 62)
    random.setstate(ck["rng"]["python"])
    torch.set_rng_state(ck["rng"]["torch"])


def test_save_is_atomic_and_leaves_no_temp_files(tmp_path: Path) -> None:
    p = checkpoint.save(tmp_path / "latest.pt", payload())
    before = p.read_bytes()
    with pytest.raises(Exception):
        checkpoint.save(p, payload(counters=lambda: 0))  # cannot be pickled: fails mid-write
    assert p.read_bytes() == before
    assert [f.name for f in tmp_path.iterdir()] == ["latest.pt"]


def test_saved_files_follow_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        p = checkpoint.save(tmp_path / "latest.pt", payload())
    finally:
        os.umask(old)
    assert p.stat().st_mode & 0o777 == 0o644


class Evil:
    def __reduce__(self) -> tuple:
        return (os.system, (f"touch {self.marker}",))


def bad_files(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    """name -> (file, expected fragment of the error)."""
    good = checkpoint.save(tmp_path / "good.pt", payload()).read_bytes()
    files = {"missing": (tmp_path / "nope.pt", "no such checkpoint file"),
             "empty": (tmp_path / "empty.pt", "empty"),
             "directory": (tmp_path, "is a directory"),
             "garbage": (tmp_path / "garbage.pt", "corrupt or truncated"),
             "truncated": (tmp_path / "truncated.pt", "corrupt or truncated"),
             "foreign": (tmp_path / "foreign.pt", "no 'mjcov-checkpoint' format marker"),
             "not a dict": (tmp_path / "list.pt", "no 'mjcov-checkpoint' format marker"),
             "future": (tmp_path / "future.pt", "format version 99 is not supported"),
             "incomplete": (tmp_path / "incomplete.pt", "missing mjcov_version"),
             "code": (tmp_path / "evil.pt", "holds Python objects"),
             "code, protocol 4": (tmp_path / "evil4.pt", "corrupt or truncated"),
             "text": (tmp_path / "notes.pt", "this file starts with b'some'")}
    files["text"][0].write_text("some notes, not a checkpoint")
    files["empty"][0].write_bytes(b"")
    files["garbage"][0].write_bytes(os.urandom(4096))
    files["truncated"][0].write_bytes(good[: len(good) // 2])
    torch.save({"state_dict": {"w": torch.zeros(2)}}, files["foreign"][0])
    torch.save([1, 2, 3], files["not a dict"][0])
    torch.save({"format": checkpoint.FORMAT, "format_version": 99}, files["future"][0])
    torch.save({"format": checkpoint.FORMAT, "format_version": 1}, files["incomplete"][0])
    Evil.marker = str(tmp_path / "pwned")
    for key, protocol in (("code", 2), ("code, protocol 4", 4)):
        with files[key][0].open("wb") as f:
            pickle.dump({"format": checkpoint.FORMAT, "x": Evil()}, f, protocol=protocol)
    return files


def test_bad_files_give_one_line_errors_naming_the_path(tmp_path: Path) -> None:
    for name, (path, fragment) in bad_files(tmp_path).items():
        with pytest.raises(CheckpointError) as e:
            checkpoint.load(path)
        msg = str(e.value)
        assert str(path) in msg and fragment in msg and "\n" not in msg, (name, msg)
    assert not (tmp_path / "pwned").exists()  # the pickle's code never ran


def check(ck: dict, **over: object) -> None:
    kw = {"env_id": "MjCoverage-v0", "env_kwargs": dict(ENV_KW), "obs_dim": 10, "act_dim": 2,
          "td3_config": {"algo": "td3", "hidden_sizes": [64, 64], "actor_lr": 1.0}} | over
    checkpoint.check_compatible(ck, "ck.pt", **kw)  # type: ignore[arg-type]


@pytest.mark.parametrize("over, fragment", [
    ({"env_kwargs": ENV_KW | {"grid_size": 60}}, "grid_size=40 in the checkpoint, 60 here"),
    ({"env_kwargs": {"grid_size": 40}}, "map_scales"),
    ({"env_id": "Pendulum-v1"}, "'MjCoverage-v0', not 'Pendulum-v1'"),
    ({"obs_dim": 11}, "obs_dim=10 in the checkpoint, 11"),
    ({"act_dim": 3}, "act_dim=2"),
    ({"td3_config": {"algo": "td3", "hidden_sizes": (256, 256)}},
     "hidden_sizes=[64, 64] in the checkpoint"),
    ({"td3_config": {"algo": "ddpg", "hidden_sizes": (64, 64)}}, "algo='td3'")])
def test_incompatible_checkpoints_are_refused(tmp_path: Path, over: dict, fragment: str) -> None:
    ck = checkpoint.load(checkpoint.save(tmp_path / "c.pt", payload()))
    check(ck)  # the matching settings pass (learning rates may differ)
    with pytest.raises(CheckpointError) as e:
        check(ck, **over)
    assert fragment in str(e.value) and "incompatible" in str(e.value) and "ck.pt" in str(e.value)


def test_env_keys_limit_the_env_arguments_that_must_match(tmp_path: Path) -> None:
    ck = checkpoint.load(checkpoint.save(tmp_path / "c.pt", payload()))
    other = ENV_KW | {"grid_size": 60, "map_scales": [1, 2]}
    check(ck, env_kwargs=other, env_keys=("map_size",))  # the differences are not checked
    with pytest.raises(CheckpointError, match="map_scales"):
        check(ck, env_kwargs=other, env_keys=("map_size", "map_scales"))


def test_state_dict_mismatch_is_a_checkpoint_error() -> None:
    with pytest.raises(CheckpointError, match="cannot load actor"):
        checkpoint.load_state(torch.nn.Linear(4, 2), torch.nn.Linear(3, 2).state_dict(),
                              "x.pt", "actor")


def test_load_learner_restores_every_network_and_optimiser_at_this_runs_rates() -> None:
    """A resume continues the saved networks and Adam moments, but with the learning rates
    it was started with (``--actor-lr``/``--critic-lr`` on resume), not the saved ones."""
    from mjcov.agent import TD3Config, make_networks, make_optimisers
    torch.manual_seed(0)
    cfg = TD3Config(hidden_sizes=(8, 8))
    nets = make_networks(5, 2, cfg)
    opts = make_optimisers(nets, cfg)
    for opt in (opts.actor, opts.critic):  # one step each, so the Adam moments are not zero
        params = [p for g in opt.param_groups for p in g["params"]]
        sum(p.sum() for p in params).backward()
        opt.step()
    ckpt = checkpoint.learner_state(nets, opts)
    fresh = make_networks(5, 2, cfg)
    fresh_opts = make_optimisers(fresh, TD3Config(hidden_sizes=(8, 8), actor_lr=1e-4,
                                                  critic_lr=2e-4))  # this run's rates
    checkpoint.load_learner(ckpt, "x.pt", fresh, fresh_opts)
    for n in checkpoint.NETWORKS:
        for a, b in zip(getattr(nets, n).state_dict().values(),
                        getattr(fresh, n).state_dict().values()):
            assert torch.equal(a, b), n
    assert [g["lr"] for g in fresh_opts.actor.param_groups] == [1e-4]
    assert [g["lr"] for g in fresh_opts.critic.param_groups] == [2e-4]
    moments = fresh_opts.critic.state_dict()["state"][0]["exp_avg"]
    assert torch.equal(moments, opts.critic.state_dict()["state"][0]["exp_avg"])
    assert moments.abs().sum() > 0


def test_replay_round_trip_and_corrupt_replay(tmp_path: Path) -> None:
    state = {"obs": np.arange(6, dtype=np.float32).reshape(3, 2), "pos": np.array(1)}
    p = checkpoint.save_replay(tmp_path / "replay.npz", state)
    back = checkpoint.load_replay(p)
    np.testing.assert_array_equal(back["obs"], state["obs"])
    for bad in (b"not a zip", p.read_bytes()[:100]):  # text; a truncated archive
        p.write_bytes(bad)
        with pytest.raises(CheckpointError, match="unreadable replay buffer") as e:
            checkpoint.load_replay(p)
        assert "pickle" not in str(e.value)  # numpy's advice to load it unsafely


def test_load_replay_reads_only_the_keys_asked_for(tmp_path: Path) -> None:
    p = checkpoint.save_replay(tmp_path / "r.npz", {"obs": np.ones((2, 2)), "step": np.array(4)})
    assert checkpoint.load_replay(p, keys=("step", "absent")) == {"step": 4}
    assert set(checkpoint.load_replay(p)) == {"obs", "step"}


def test_remove_replays_except_keeps_the_named_file_and_others_and_clears_dead_partials(
        tmp_path: Path) -> None:
    gone = int(Path("/proc/sys/kernel/pid_max").read_text()) + 1  # no process has this id
    live = os.getpid()  # a save still going: its writer runs
    names = ["replay-100.npz", "replay-200.npz", "replay.npz", "latest.pt", "other.npz",
             f".replay-300.npz.{gone}.ab.tmp", f".replay-400.npz.{live}.cd.tmp",
             f".latest.pt.{gone}.ef.tmp"]
    for name in names:
        (tmp_path / name).write_bytes(b"x")
    checkpoint.remove_replays_except(tmp_path, keep="replay-200.npz")
    assert sorted(f.name for f in tmp_path.iterdir()) == sorted(
        [f".replay-400.npz.{live}.cd.tmp", f".latest.pt.{gone}.ef.tmp", "latest.pt",
         "other.npz", "replay-200.npz"])
    assert checkpoint.replay_name(200) == "replay-200.npz"


def test_restore_replay_loads_only_the_file_the_checkpoint_names(tmp_path: Path) -> None:
    from mjcov.replay import ReplayBuffer

    src = ReplayBuffer(8, 3, 2)
    for i in range(5):
        src.add(np.full(3, i), np.zeros(2), float(i), np.full(3, i + 1), False)
    ckpt_path = tmp_path / "latest.pt"
    checkpoint.save_replay(tmp_path / "replay.npz", src.state_dict() | {"step": np.array(7)})
    ckpt = {"replay_file": "replay.npz"}  # no replay_step: the file of the checkpoint's step

    def restore(ck: dict, step: int) -> tuple[str, int | None]:
        return checkpoint.restore_replay(ck, ckpt_path, dst, step)

    dst = ReplayBuffer(8, 3, 2)
    assert restore({}, 7) == ("not restored (none was saved with this checkpoint)"
                              + checkpoint.EMPTY_REPLAY, None)
    assert "from step 7, not 9" in restore(ckpt, 9)[0]
    assert "from step 7, not 5" in restore(ckpt | {"replay_step": 5}, 9)[0]
    assert len(dst) == 0
    restored, at = restore(ckpt, 7)
    assert "restored (5 transitions" in restored and checkpoint.EMPTY_REPLAY not in restored
    assert at == 7 and "lost" not in restored
    np.testing.assert_array_equal(dst.reward[:5], src.reward[:5])
    older, at = restore(ckpt | {"replay_step": 7}, 9)  # saved before the run died at 9
    assert at == 7 and older.endswith("saved 2 steps before the checkpoint: the transitions "
                                      "since are lost)")
    (tmp_path / "replay.npz").unlink()
    assert "is missing" in restore(ckpt, 7)[0]
    for missing in ({}, ckpt):  # every empty buffer says what it costs
        assert restore(missing, 7)[0].endswith(checkpoint.EMPTY_REPLAY)


def test_mean_state_is_exact_and_refuses_a_mismatch() -> None:
    a = {"w": torch.tensor([1.0, 2.0]), "b": torch.tensor(3.0)}
    b = {"w": torch.tensor([3.0, 6.0]), "b": torch.tensor(-3.0)}
    c = {"w": torch.tensor([2.0, 1.0]), "b": torch.tensor(6.0)}
    mean = checkpoint.mean_state([a, b, c])
    assert torch.equal(mean["w"], torch.tensor([2.0, 3.0]))
    assert torch.equal(mean["b"], torch.tensor(2.0))
    alone = checkpoint.mean_state([a])["w"]
    assert torch.equal(alone, a["w"]) and alone is not a["w"]
    for bad in ({"w": torch.zeros(3), "b": torch.tensor(0.0)}, {"w": torch.zeros(2)}):
        with pytest.raises(ValueError, match="state dict 1 does not match"):
            checkpoint.mean_state([a, bad])
    with pytest.raises(ValueError, match="at least one"):
        checkpoint.mean_state([])
