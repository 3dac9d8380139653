"""scripts/average_policy.py: the mean actor of several checkpoints, as a policy file."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mjcov import checkpoint
from mjcov.config import EnvConfig
from mjcov.rollout import CheckpointPolicy

from episode_scripts import assert_one_line_error, run_script  # first: puts scripts/ on the path
import average_policy
from policy_files import write_policy

ENV = {"grid_size": 16}


def _sources(tmp_path, n: int = 3) -> list[str]:
    """n policy files of one env, their actors seeded apart (random first layers)."""
    paths = []
    for i in range(n):
        torch.manual_seed(i)
        paths.append(str(write_policy(tmp_path / f"step-{i}.pt", ENV, drive=(0.1 * i, -0.2))))
    return paths


def test_the_average_is_the_mean_of_each_parameter_and_loads_as_a_policy(tmp_path) -> None:
    src = _sources(tmp_path)
    dst = tmp_path / "avg.pt"
    r = run_script("average_policy.py", *src, str(dst))
    assert r.returncode == 0 and "mean actor of 3" in r.stdout, r.stderr
    avg = checkpoint.load(dst)
    actors = [checkpoint.load(p)["networks"]["actor"] for p in src]
    for name, value in avg["networks"]["actor"].items():
        torch.testing.assert_close(value, sum(a[name] for a in actors) / 3)
    assert not torch.equal(avg["networks"]["actor"]["obs_layer.weight"],
                           actors[-1]["obs_layer.weight"])
    assert avg["averaged_from"] == {"net": "actor", "sources": src}
    assert set(avg["networks"]) == {"actor"} and avg["replay_file"] is None
    policy = CheckpointPolicy.load(dst)
    mean_drive = np.tanh(np.mean([np.arctanh(0.1 * i) for i in range(3)]))
    assert policy.act(np.zeros(int(avg["obs_dim"]), np.float32), {}) == pytest.approx(
        [mean_drive, -0.2], abs=1e-6)


def test_net_actor_target_averages_the_target_actors(tmp_path) -> None:
    src = _sources(tmp_path, 2)
    for i, p in enumerate(src):  # a trainer's checkpoint: its target actor differs
        ck = checkpoint.load(p)
        target = {k: v + 10.0 * (i + 1) for k, v in ck["networks"]["actor"].items()}
        ck["networks"]["actor_target"] = target
        checkpoint.save(p, {k: v for k, v in ck.items() if not k.startswith("format")})
    assert average_policy.main([*src, str(tmp_path / "t.pt"), "--net", "actor_target"]) == 0
    got = checkpoint.load(tmp_path / "t.pt")["networks"]["actor"]
    for name, value in got.items():
        want = sum(checkpoint.load(p)["networks"]["actor_target"][name] for p in src) / 2
        torch.testing.assert_close(value, want)


def test_a_setting_left_out_reads_as_its_default(tmp_path) -> None:
    """A run resumed after a new env setting was added saves it; its older checkpoints
    lack it. They are one run, and average."""
    old = _sources(tmp_path, 1)[0]
    new = write_policy(tmp_path / "new.pt", EnvConfig.from_kwargs(**ENV).to_kwargs())
    assert average_policy.main([old, str(new), str(tmp_path / "avg.pt")]) == 0


def test_bad_sources_get_one_line_errors(tmp_path, capsys) -> None:
    src = _sources(tmp_path, 2)
    other = str(write_policy(tmp_path / "other.pt", {"grid_size": 20}))
    out = str(tmp_path / "out.pt")
    seed1 = checkpoint.load(src[1])  # another training seed of the same recipe
    seed1["train_config"] = {"seed": 1}
    seeded = str(checkpoint.save(tmp_path / "seed1.pt",
                                 {k: v for k, v in seed1.items() if not k.startswith("format")}))
    cases = [([*src, other, out], f"{other}: env setting grid_size differs"),
             ([src[0], seeded, out], "seed1.pt: training seed differs"),
             ([src[0], str(tmp_path / "gone.pt"), out], "gone.pt: no such checkpoint"),
             ([*src, out, "--net", "actor_target"], "has no actor_target")]
    for argv, named in cases:
        assert average_policy.main(argv) == 2
        err = capsys.readouterr().err
        assert named in err and err.count("\n") == 1, err
    assert not (tmp_path / "out.pt").exists()
    assert_one_line_error(run_script("average_policy.py", src[0], src[0]), "is one of the sources")
