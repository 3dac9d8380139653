"""The TD3 update, checked against hand-computed targets with constructed critics."""

from __future__ import annotations

import copy
import dataclasses

import pytest
import torch
from torch import nn

from mjcov.agent import (Batch, Networks, TD3Config, make_networks, make_optimisers, obs_dtype,
                         polyak_update, preact_excess, td3_update)
from mjcov.networks import Actor, Critics, InputLayer

OBS, ACT, B = 3, 2, 64


class ConstActor(Actor):
    """pi(s) = value for every state (a target actor we can reason about); it keeps the
    real actor's parameters so that the soft target update still has tensors to move."""

    def __init__(self, value: float) -> None:
        super().__init__(OBS, ACT, (8, 8))
        self.value = value

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.full((obs.shape[0], ACT), self.value)


class ActionCritic(Critics):
    """Q_i(s, a) = a[:, 0] + offsets[i]: reveals the target action, heads distinguishable."""

    def __init__(self, offsets: list[float]) -> None:
        super().__init__(OBS, ACT, (8, 8), num=len(offsets))
        self.offsets = torch.tensor(offsets).unsqueeze(1)

    def forward(self, obs: torch.Tensor, action: torch.Tensor,
                heads: int | None = None) -> torch.Tensor:
        q = action[:, 0].unsqueeze(0) + self.offsets
        return q if heads is None else q[:heads]


def setup(cfg: TD3Config, actor_target: nn.Module | None = None,
          critic_target: nn.Module | None = None) -> tuple[Networks, object]:
    torch.manual_seed(0)
    nets = make_networks(OBS, ACT, dataclasses.replace(cfg, hidden_sizes=(8, 8)))
    if actor_target is not None:
        nets.actor_target = actor_target
    if critic_target is not None:
        nets.critic_target = critic_target
    return nets, make_optimisers(nets, cfg)


def batch(terminated: torch.Tensor | None = None, reward: float = 0.5) -> Batch:
    g = torch.Generator().manual_seed(1)
    term = torch.zeros(B) if terminated is None else terminated
    return Batch(torch.randn(B, OBS, generator=g), torch.rand(B, ACT, generator=g) * 2 - 1,
                 torch.full((B,), reward), torch.randn(B, OBS, generator=g), term)


def snapshot(module: nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def changed(before: list[torch.Tensor], module: nn.Module) -> bool:
    return any(not torch.equal(a, b) for a, b in zip(before, module.parameters()))


def test_target_takes_the_min_of_the_twins_and_stops_at_termination() -> None:
    cfg = TD3Config(gamma=0.9, policy_noise=0.0)
    nets, opts = setup(cfg, ConstActor(0.0), ActionCritic([3.0, 1.0]))  # Q'1 = 3, Q'2 = 1
    term = (torch.arange(B) % 2).float()
    out = td3_update(nets, opts, batch(term), step=1, cfg=cfg)
    expected = 0.5 + 0.9 * (1 - term) * 1.0  # min(3, 1) = 1, zero where terminated
    torch.testing.assert_close(out["target"], expected)


def test_n_step_targets_discount_the_bootstrap_by_gamma_to_the_steps() -> None:
    cfg = TD3Config(gamma=0.9, policy_noise=0.0, n_step=3)
    nets, opts = setup(cfg, ConstActor(0.0), ActionCritic([3.0, 1.0]))
    steps = (torch.arange(B) % 3 + 1).float()  # 1, 2, 3, 1, ...
    out = td3_update(nets, opts, batch()._replace(steps=steps), step=1, cfg=cfg)
    torch.testing.assert_close(out["target"], 0.5 + 0.9 ** steps * 1.0)


def test_target_smoothing_noise_is_clipped() -> None:
    cfg = TD3Config(gamma=1.0, policy_noise=10.0, noise_clip=0.3)
    nets, opts = setup(cfg, ConstActor(0.0), ActionCritic([0.0, 5.0]))
    out = td3_update(nets, opts, batch(reward=0.0), step=1, cfg=cfg)
    noise = out["target"]  # y = 0 + 1 * (0 + clipped noise)
    assert noise.abs().max() <= 0.3 + 1e-6
    assert (noise.abs() > 0.299).float().mean() > 0.9  # std 10: nearly all clipped
    assert noise.min() < 0 < noise.max()


def test_noisy_target_action_stays_in_bounds() -> None:
    cfg = TD3Config(gamma=1.0, policy_noise=10.0, noise_clip=0.5)
    nets, opts = setup(cfg, ConstActor(0.9), ActionCritic([0.0, 0.0]))
    out = td3_update(nets, opts, batch(reward=0.0), step=1, cfg=cfg)
    assert out["target"].max() <= 1.0 and out["target"].min() >= 0.4 - 1e-6


def test_ddpg_has_one_critic_no_smoothing_and_no_delay() -> None:
    cfg = TD3Config(algo="ddpg", gamma=0.5, policy_noise=10.0)
    assert make_networks(OBS, ACT, cfg).critic.num == 1
    nets, opts = setup(cfg, ConstActor(0.2), ActionCritic([0.0]))
    out = td3_update(nets, opts, batch(reward=1.0), step=1, cfg=cfg)
    torch.testing.assert_close(out["target"], torch.full((B,), 1.0 + 0.5 * 0.2))
    nets, opts = setup(cfg)
    for step in (1, 2, 3):
        before = snapshot(nets.actor), snapshot(nets.actor_target)
        td3_update(nets, opts, batch(), step=step, cfg=cfg)
        assert changed(before[0], nets.actor) and changed(before[1], nets.actor_target)


@pytest.mark.parametrize("delay", [2, 3])
def test_actor_and_targets_change_only_every_policy_delay_updates(delay: int) -> None:
    cfg = TD3Config(policy_delay=delay)
    nets, opts = setup(cfg)
    for step in range(1, 2 * delay + 1):
        names = ("actor", "critic", "actor_target", "critic_target")
        before = {n: snapshot(getattr(nets, n)) for n in names}
        out = td3_update(nets, opts, batch(), step=step, cfg=cfg)
        due = step % delay == 0
        assert changed(before["critic"], nets.critic)
        for name in ("actor", "actor_target", "critic_target"):
            assert changed(before[name], getattr(nets, name)) == due, (name, step)
        assert ("actor_loss" in out) == due


def test_polyak_update_is_exact() -> None:
    target = [torch.zeros(4), torch.full((2, 2), 8.0)]
    online = [torch.full((4,), 4.0), torch.zeros(2, 2)]
    polyak_update(target, online, 0.25)
    assert torch.equal(target[0], torch.full((4,), 1.0))
    assert torch.equal(target[1], torch.full((2, 2), 6.0))
    g = torch.Generator().manual_seed(0)
    t, o = torch.randn(1000, generator=g), torch.randn(1000, generator=g)
    expected = (1 - 0.005) * t.double() + 0.005 * o.double()
    polyak_update([t], [o], 0.005)
    torch.testing.assert_close(t.double(), expected, rtol=3e-7, atol=1e-8)  # float32 rounding
    polyak_update([t], [o], 1.0)
    assert torch.equal(t, o)


def test_critic_heads_are_independent_and_q1_is_head_zero() -> None:
    torch.manual_seed(0)
    critic = Critics(OBS, ACT, (8, 8), num=2)
    obs, act = torch.randn(5, OBS), torch.randn(5, ACT)
    q = critic(obs, act)
    assert q.shape == (2, 5)
    torch.testing.assert_close(critic(obs, act, heads=1)[0], q[0])
    with torch.no_grad():
        critic.obs_layer.weight[:, 8:] += 1.0  # head 2's first layer
        critic.weights[-1][1] += 1.0
    torch.testing.assert_close(critic(obs, act)[0], q[0])
    assert not torch.allclose(critic(obs, act)[1], q[1])


def test_layer_normed_critic_heads_are_normed_mlps_of_their_own() -> None:
    """Each head is an MLP of its own with layer_norm(x) * gain + offset before each ReLU."""
    torch.manual_seed(0)
    critic = Critics(OBS, ACT, (8, 8), num=2, layer_norm=True)
    with torch.no_grad():
        for g, o in zip(critic.norm_gains, critic.norm_offsets):
            g.uniform_(0.5, 2.0), o.uniform_(-1.0, 1.0)  # not the identity they start as
    obs, act = torch.randn(5, OBS), torch.randn(5, ACT)
    q = critic(obs, act)
    for h in range(2):
        cols = slice(8 * h, 8 * h + 8)
        x = obs @ critic.obs_layer.weight[:, cols] + act @ critic.act_layer.weight[:, cols]
        x = x + critic.act_layer.bias[cols]
        for i, (w, b) in enumerate(zip(critic.weights, critic.biases)):
            mean, var = x.mean(-1, keepdim=True), x.var(-1, unbiased=False, keepdim=True)
            x = (x - mean) / torch.sqrt(var + 1e-5) * critic.norm_gains[i][h]
            x = (x + critic.norm_offsets[i][h]).relu() @ w[h] + b[h]
        torch.testing.assert_close(q[h], x.squeeze(-1))
    torch.testing.assert_close(critic(obs, act, heads=1)[0], q[0])
    plain = Critics(OBS, ACT, (8, 8), num=2)
    plain.load_state_dict({k: v for k, v in critic.state_dict().items() if "norm" not in k})
    assert not torch.allclose(plain(obs, act), q)  # the norm is not a no-op


def test_critic_layer_norm_leaves_the_actor_and_trains() -> None:
    cfg = TD3Config(critic_layer_norm=True, policy_delay=1)
    nets, opts = setup(cfg)
    plain = make_networks(OBS, ACT, TD3Config())
    assert nets.actor.state_dict().keys() == plain.actor.state_dict().keys()
    before = copy.deepcopy(nets.critic.norm_gains[0])
    td3_update(nets, opts, batch(), step=1, cfg=cfg)
    assert not torch.equal(before, nets.critic.norm_gains[0])  # the gains learn


def test_actor_loss_leaves_the_critic_gradients_alone() -> None:
    cfg = TD3Config(policy_delay=1)
    nets, opts = setup(cfg)
    td3_update(nets, opts, batch(), step=1, cfg=cfg)
    assert all(p.requires_grad for p in nets.critic.parameters())
    assert all(not p.requires_grad for p in nets.critic_target.parameters())


def test_actor_starts_far_from_tanh_saturation() -> None:
    torch.manual_seed(0)
    actor = Actor(100, ACT, (256, 256), init_scale=3e-3)
    pre = actor.preact(torch.randn(512, 100) * 3)
    assert pre.abs().max() < 0.1


def test_bfloat16_input_layer_is_close_to_float32_and_exact_for_single_rows() -> None:
    torch.manual_seed(0)
    layer = InputLayer(500, 64, 0.05, dtype=torch.bfloat16)
    ref = copy.deepcopy(layer)
    ref.dtype = torch.float32
    x = torch.rand(128, 500)
    torch.testing.assert_close(layer(x), ref(x), rtol=0.05, atol=0.02)
    assert torch.equal(layer(x[:1]), ref(x[:1]))  # acting on one observation: float32
    layer(x).sum().backward()
    assert layer.weight.grad is not None and layer.weight.grad.dtype == torch.float32


def test_obs_dtype_follows_the_setting() -> None:
    assert obs_dtype(TD3Config(obs_matmul="float32"), "cpu", 2070) == torch.float32
    assert obs_dtype(TD3Config(obs_matmul="bfloat16"), "cpu", 4) == torch.bfloat16
    assert obs_dtype(TD3Config(), "cpu", 2070) in (torch.float32, torch.bfloat16)
    assert obs_dtype(TD3Config(), "cpu", 4) == torch.float32  # too small to gain


@pytest.mark.parametrize("kwargs, fragment", [
    ({"algo": "sac"}, "algo='sac'"), ({"gamma": 1.5}, "gamma=1.5"),
    ({"hidden_sizes": ()}, "hidden_sizes"),
    ({"policy_delay": 0}, "policy_delay=0"), ({"batch_size": 2.5}, "batch_size=2.5")])
def test_config_errors_are_one_line_and_name_the_value(kwargs: dict, fragment: str) -> None:
    with pytest.raises(ValueError) as e:
        TD3Config(**kwargs)
    assert fragment in str(e.value) and "\n" not in str(e.value)


def test_preact_excess_counts_only_what_lies_beyond_the_margin() -> None:
    z = torch.tensor([-3.0, -1.0, 0.0, 0.5, 2.0])
    torch.testing.assert_close(preact_excess(z, 1.5), torch.tensor([1.5, 0.0, 0.0, 0.0, 0.5]))
    assert preact_excess(z, 0.0) is z  # margin 0: the old penalty, the same tensor


def test_preact_margin_leaves_an_unsaturated_actor_alone() -> None:
    """Inside the margin the penalty adds nothing: the same update as with no penalty."""
    results = []
    for penalty in (0.0, 10.0):
        torch.manual_seed(0)
        cfg = TD3Config(policy_delay=1, preact_penalty=penalty, preact_margin=1.5)
        nets, opts = setup(cfg)
        td3_update(nets, opts, batch(), step=1, cfg=cfg)
        results.append([p.detach().clone() for p in nets.actor.parameters()])
    assert all(torch.equal(a, b) for a, b in zip(*results))
    torch.manual_seed(0)
    cfg = TD3Config(policy_delay=1, preact_penalty=10.0)  # no margin: the pull towards zero
    nets, opts = setup(cfg)
    td3_update(nets, opts, batch(), step=1, cfg=cfg)
    assert not all(torch.equal(a, b) for a, b in zip(results[0], nets.actor.parameters()))


def test_a_learner_too_big_for_memory_is_refused_before_torch_allocates_it() -> None:
    from mjcov.agent import check_learner_fits, learner_bytes

    cfg = TD3Config(hidden_sizes=(4,))  # by hand: actor 3*4+5*2, each critic 5*4+5*1
    assert learner_bytes(2, 2, cfg) == 4 * 5 * (22 + 2 * 25)
    check_learner_fits(2, 2, cfg, limit=learner_bytes(2, 2, cfg))
    big = TD3Config(hidden_sizes=(65536, 65536))
    with pytest.raises(ValueError, match=r"hidden_sizes=\(65536, 65536\) needs about .* more "
                                         r"than the 1.0 GiB of memory available"):
        check_learner_fits(387, 2, big, limit=2**30)


RECIPE_LAYOUT = {"ranges": (0, 16, (16,)), "motion": (16, 22, (6,)),
                 "maps": (22, 382, (5, 2, 6, 6)), "compass": (382, 386, (4,)),
                 "clock": (386, 387, (1,))}
"""The shipped recipe's observation layout (387 numbers: MAPS=6, compass, clock)."""


@pytest.mark.parametrize("channels, actor_sum, critic_sum, next_draw", [
    (0, 4582.6144, 9195.1893, 0.9373682737), (16, 3906.8636, 7693.9153, 0.0473330617)])
def test_fresh_networks_draw_what_published_runs_drew(channels: int, actor_sum: float,
                                                      critic_sum: float,
                                                      next_draw: float) -> None:
    """Runs are reproduced bit for bit from their seed, so a refactor must not change
    which random numbers the networks take: their weights' absolute sums and torch's next
    draw after them, pinned at seed 0 (measured at 47feedc, equal to 638e0ff's)."""
    torch.manual_seed(0)
    nets = make_networks(387, 2, TD3Config(map_conv_channels=channels), "cpu", RECIPE_LAYOUT)
    with torch.no_grad():
        sums = [sum(float(p.double().abs().sum()) for p in net.parameters())
                for net in (nets.actor, nets.critic)]
    assert sums == pytest.approx([actor_sum, critic_sum], rel=1e-7)
    assert float(torch.rand(1)) == pytest.approx(next_draw, rel=1e-7)
