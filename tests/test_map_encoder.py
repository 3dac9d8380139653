"""The CNN over the observation's map crops (TD3Config.map_conv_channels): its shapes, its
reading of the crops, the networks it goes into, and a policy file that carries it."""

from __future__ import annotations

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
from toy_envs import QUIET

# 3 numbers before the crops, crops of 2 scales x 2 kinds x 4 x 4 (64), 2 after: 69 in all
MAPS = (3, 67, (2, 2, 4, 4))
OBS = 69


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
    enc = MapEncoder(MAPS, OBS, channels=1)
    first = enc.conv[0]
    with torch.no_grad():
        first.weight.zero_()
        first.bias.zero_()
        first.weight[0, 2, 1, 1] = 1.0  # reads image channel 2 only: scale 1, kind 0
    def encoded(scale: int, kind: int) -> torch.Tensor:
        obs = torch.zeros(1, OBS)
        crops = obs[:, 3:67].view(1, 2, 2, 4, 4)
        crops[0, scale, kind, 0, 0] = 1.0
        return enc(obs)[0, 3:-2]
    assert encoded(1, 0).abs().sum() > 0
    for scale, kind in ((0, 0), (0, 1), (1, 1)):
        assert torch.equal(encoded(scale, kind), encoded(0, 0)), (scale, kind)


@pytest.mark.parametrize("maps", [(3, 60, (2, 2, 4, 4)), (3, 67, (2, 4, 4)), (60, 124, (2, 2, 4, 4))])
def test_a_layout_the_encoder_cannot_read_is_a_one_line_error(maps: tuple) -> None:
    with pytest.raises(ValueError, match=r"maps=.* must be \(start, stop"):
        MapEncoder(maps, OBS, channels=4)


def test_config_range_and_an_observation_without_crops_are_clear_errors() -> None:
    with pytest.raises(ValueError, match="map_conv_channels=-1"):
        TD3Config(map_conv_channels=-1)
    with pytest.raises(ValueError, match="map_conv_channels=4 needs an observation with map"):
        make_networks(OBS, 2, TD3Config(map_conv_channels=4), layout={"obs": (0, OBS, (OBS,))})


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


def test_a_trained_cnn_policy_loads_for_evaluation_and_refuses_a_resume_without_it(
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
    plain = TrainConfig(total_steps=30, learning_starts=10, eval_every=30, eval_episodes=1,
                        eval_max_steps=3, buffer_size=50, resume=str(tmp_path / "latest.pt"),
                        out=str(tmp_path / "again"), **QUIET)
    with pytest.raises(checkpoint.CheckpointError, match="map_conv_channels=3 in the checkpoint"):
        Trainer(plain, TD3Config(hidden_sizes=(8,), batch_size=8), env_cfg, log=lambda s: None)
