"""The CNN over the observation's map crops (TD3Config.map_conv_channels): its shapes, its
reading of the crops, the networks it goes into, and a policy file that carries it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch

from mjcov import checkpoint
from mjcov.agent import TD3Config, make_networks, make_optimisers, td3_update, to_batch
from mjcov.config import EnvConfig, WorldConfig
from mjcov.networks import MapEncoder
from mjcov.rollout import CheckpointPolicy
from mjcov.train import TrainConfig, Trainer
from toy_envs import QUIET, PointGoal

# 3 numbers before the crops, crops of 2 scales x 2 kinds x 4 x 4 (64), 2 after: 69 in all
MAPS = (3, 67, (2, 2, 4, 4))
OBS = 69


@pytest.mark.parametrize("h, w, out", [(4, 4, (2, 2)), (5, 3, (3, 2)), (7, 6, (4, 3))])
def test_encoder_output_width_for_even_and_odd_crops(h: int, w: int, out: tuple) -> None:
    torch.manual_seed(0)
    maps = (3, 3 + 4 * h * w, (2, 2, h, w))
    enc = MapEncoder(maps, 3 + 4 * h * w + 2, channels=5)
    assert enc.out_dim == 3 + 5 * out[0] * out[1] + 2  # stride 2: ceil(h / 2) x ceil(w / 2)
    assert enc(torch.randn(2, 3 + 4 * h * w + 2)).shape == (2, enc.out_dim)


def test_encoder_shapes_and_passes_the_other_parts_through() -> None:
    torch.manual_seed(0)
    enc = MapEncoder(MAPS, OBS, channels=5)
    assert enc.out_dim == 3 + 5 * 2 * 2 + 2  # stride 2 halves 4x4 to 2x2
    obs = torch.randn(7, OBS)
    out = enc(obs)
    assert out.shape == (7, enc.out_dim)
    assert torch.equal(out[:, :3], obs[:, :3]) and torch.equal(out[:, -2:], obs[:, -2:])
    other = obs.clone()
    other[:, 3:67] = torch.randn(7, 64)  # new crops: only the encoded columns change
    moved = enc(other)
    assert torch.equal(moved[:, :3], out[:, :3]) and torch.equal(moved[:, -2:], out[:, -2:])
    assert not torch.equal(moved[:, 3:-2], out[:, 3:-2])


def test_encoder_stacks_scales_and_kinds_as_image_channels_in_layout_order() -> None:
    torch.manual_seed(0)
    enc = MapEncoder(MAPS, OBS, channels=1)
    first = enc.conv[0]
    with torch.no_grad():
        first.weight.zero_()
        first.bias.zero_()
        first.weight[0, 2, 1, 1] = 1.0  # reads image channel 2 only: scale 1, kind 0

    def first_layer(scale: int, kind: int) -> torch.Tensor:
        """The first convolution's output for crops that are 0 but one cell."""
        obs = torch.zeros(1, OBS)
        obs[:, 3:67].view(1, 2, 2, 4, 4)[0, scale, kind, 2, 1] = 1.0
        image = obs[:, 3:67].reshape(1, *enc.image)
        assert torch.equal(enc(obs)[:, 3:-2], enc.conv[2:](enc.conv[:2](image)))
        return enc.conv[:2](image)

    assert first_layer(1, 0)[0, 0, 2, 1] == 1.0  # the cell, where the 3x3 kernel centres
    for scale, kind in ((0, 0), (0, 1), (1, 1)):
        assert first_layer(scale, kind).abs().sum() == 0, (scale, kind)


@pytest.mark.parametrize("maps", [(3, 60, (2, 2, 4, 4)), (3, 67, (2, 4, 4)),
                                  (60, 124, (2, 2, 4, 4))])
def test_a_layout_the_encoder_cannot_read_is_a_one_line_error(maps: tuple) -> None:
    with pytest.raises(ValueError, match=r"maps=.* must be \(start, stop"):
        MapEncoder(maps, OBS, channels=4)


def test_config_range_and_an_observation_without_crops_are_clear_errors() -> None:
    with pytest.raises(ValueError, match="map_conv_channels=-1"):
        TD3Config(map_conv_channels=-1)
    with pytest.raises(ValueError, match="map_conv_channels=4 needs an observation with map"):
        make_networks(OBS, 2, TD3Config(map_conv_channels=4), layout={"obs": (0, OBS, (OBS,))})
    with pytest.raises(ValueError, match="no layout was given"):
        make_networks(OBS, 2, TD3Config(map_conv_channels=4))


def test_a_trainer_refuses_a_cnn_on_an_env_without_maps_before_it_allocates_replay(
        tmp_path: Path) -> None:
    lines: list[str] = []
    cfg = TrainConfig(total_steps=10, out=str(tmp_path / "run"), **QUIET)
    with pytest.raises(ValueError, match="map_conv_channels=4 needs an observation with map"):
        Trainer(cfg, TD3Config(hidden_sizes=(8,), map_conv_channels=4), EnvConfig(),
                env_fn=PointGoal, log=lines.append)
    assert not any("replay buffer" in line for line in lines), lines
    assert not (tmp_path / "run").exists()


def test_each_network_has_its_own_encoder_and_the_update_trains_both() -> None:
    torch.manual_seed(0)
    cfg = TD3Config(hidden_sizes=(16,), map_conv_channels=4, batch_size=8, policy_delay=1)
    nets = make_networks(OBS, 2, cfg, layout={"maps": MAPS})
    opts = make_optimisers(nets, cfg)
    assert nets.actor.encoder is not nets.critic.encoder
    assert nets.actor_target.encoder is not nets.actor.encoder
    before = {n: [p.clone() for p in getattr(nets, n).encoder.parameters()]
              for n in ("actor", "critic", "actor_target")}
    rng = np.random.default_rng(0)
    arrays = (rng.normal(size=(8, OBS)).astype(np.float32),
              rng.uniform(-1, 1, (8, 2)).astype(np.float32), rng.normal(size=8).astype(np.float32),
              rng.normal(size=(8, OBS)).astype(np.float32), np.zeros(8, np.float32))
    td3_update(nets, opts, to_batch(arrays, "cpu", torch.float32), 1, cfg)
    for n, params in before.items():
        after = list(getattr(nets, n).encoder.parameters())
        assert not all(torch.equal(a, b) for a, b in zip(params, after)), n


def test_a_cnn_run_resumes_loads_for_evaluation_and_refuses_a_resume_without_it(
        tmp_path: Path) -> None:
    env_cfg = EnvConfig(world=WorldConfig(grid_size=20), map_size=4, map_scales=(1, 2, 4))
    td3 = TD3Config(hidden_sizes=(8,), map_conv_channels=3, batch_size=8)
    cfg = TrainConfig(total_steps=20, learning_starts=10, eval_every=20, eval_episodes=1,
                      eval_max_steps=3, buffer_size=50, out=str(tmp_path), **QUIET)
    trainer = Trainer(cfg, td3, env_cfg, log=lambda s: None)
    trainer.run()
    policy = CheckpointPolicy.load(tmp_path / "latest.pt")
    obs = np.random.default_rng(1).uniform(0, 1, trainer.obs_dim).astype(np.float32)
    np.testing.assert_allclose(policy.actor(torch.from_numpy(obs)[None])[0].detach().numpy(),
                               trainer.act(obs), rtol=0, atol=1e-6)
    more = TrainConfig(total_steps=30, learning_starts=10, eval_every=30, eval_episodes=1,
                       eval_max_steps=3, buffer_size=50, resume=str(tmp_path / "latest.pt"),
                       out=str(tmp_path / "again"), **QUIET)
    resumed = Trainer(more, td3, env_cfg, log=lambda s: None)
    for n in ("actor", "critic", "critic_target"):  # the encoders come back as saved
        for a, b in zip(getattr(trainer.nets, n).encoder.parameters(),
                        getattr(resumed.nets, n).encoder.parameters()):
            assert torch.equal(a, b), n
    moments = resumed.opts.critic.state_dict()["state"]
    assert moments and all(s["exp_avg"].abs().sum() > 0 for s in moments.values())
    assert resumed.run().step == 30
    with pytest.raises(checkpoint.CheckpointError, match="map_conv_channels=3 in the checkpoint"):
        Trainer(dataclasses.replace(more, out=str(tmp_path / "third")),
                TD3Config(hidden_sizes=(8,), batch_size=8), env_cfg, log=lambda s: None)


def test_auto_picks_the_matmul_dtype_for_the_width_after_the_cnn(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """With matrix units (AMX faked here), auto's bfloat16 depends on the first layer's
    width: 300 raw numbers take bfloat16, a CNN that shrinks them to 140 keeps float32."""
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: True)
    maps = (3, 3 + 2 * 2 * 8 * 8, (2, 2, 8, 8))  # 256 crop numbers, 300 in all
    mlp = make_networks(300, 2, TD3Config(hidden_sizes=(8, 8)), layout={"maps": maps})
    cnn = make_networks(300, 2, TD3Config(hidden_sizes=(8, 8), map_conv_channels=6),
                        layout={"maps": maps})
    assert cnn.actor.encoder.out_dim == 3 + 6 * 4 * 4 + 41 < 256
    assert mlp.actor.obs_layer.dtype == mlp.critic.obs_layer.dtype == torch.bfloat16
    assert cnn.actor.obs_layer.dtype == cnn.critic.obs_layer.dtype == torch.float32


def test_make_networks_draws_the_actor_as_build_actor_does() -> None:
    """The actor (CNN first, then its layers) starts from the same weights either way, so
    make_networks choosing the dtype from the CNN's width left every run's init as it was."""
    from mjcov.agent import build_actor
    cfg = TD3Config(hidden_sizes=(8, 8), map_conv_channels=4)
    torch.manual_seed(3)
    made = make_networks(OBS, 2, cfg, layout={"maps": MAPS}).actor.state_dict()
    torch.manual_seed(3)
    built = build_actor(OBS, 2, cfg, {"maps": MAPS}).state_dict()
    assert made.keys() == built.keys()
    for k in made:
        assert torch.equal(made[k], built[k]), k
