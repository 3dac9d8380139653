"""TD3 (and its DDPG ablation): the actor, batched twin critics and one readable update.

Actions live in [-1, 1]^act_dim (the actor ends in tanh); the trainer rescales them to the
env's bounds. DDPG is the same code with one critic, no target smoothing and no delay.
"""

from __future__ import annotations

import contextlib
import copy
import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import torch
from torch import nn

from mjcov.config import check_range


@dataclass(frozen=True)
class TD3Config:
    """TD3 / DDPG hyperparameters; defaults follow Fujimoto et al.'s reference TD3."""

    algo: Literal["td3", "ddpg"] = "td3"
    """td3: twin critics, target smoothing, delayed actor; ddpg: one critic, none of those."""
    hidden_sizes: tuple[int, ...] = (256, 256)
    """Widths of the ReLU hidden layers of the actor and of each critic."""
    actor_lr: float = 3e-4
    """Adam learning rate of the actor."""
    critic_lr: float = 3e-4
    """Adam learning rate of the critics."""
    batch_size: int = 256
    """Transitions per update, sampled uniformly from the replay buffer."""
    gamma: float = 0.99
    """Discount factor."""
    tau: float = 0.005
    """Polyak factor of the soft target updates: target <- (1 - tau) target + tau online."""
    policy_noise: float = 0.2
    """Std of the Gaussian noise added to the target action (TD3 target policy smoothing)."""
    noise_clip: float = 0.5
    """The target smoothing noise is clipped to [-noise_clip, noise_clip]."""
    policy_delay: int = 2
    """Critic updates per actor and target update (TD3's delayed policy updates)."""
    exploration_noise: float = 0.1
    """Std of the Gaussian noise added to the actor's action while collecting data."""
    actor_init_scale: float = 3e-3
    """The actor's last layer starts in U(-s, s), so tanh starts far from saturation."""
    preact_penalty: float = 1e-3
    """Weight of mean(pre-tanh action^2) in the actor loss: pulls a saturated actor back."""
    obs_matmul: Literal["auto", "float32", "bfloat16"] = "auto"
    """Precision of the big observation-side matmuls (first layers); all else, the weights
    and Adam stay float32. auto: bfloat16 for observations of 256+ dims where the chip has
    bf16 matrix units (x86 AMX, CUDA with bf16), else float32."""

    def __post_init__(self) -> None:
        if self.algo not in ("td3", "ddpg"):
            raise ValueError(f"algo={self.algo!r} must be one of: td3, ddpg")
        sizes = tuple(self.hidden_sizes)
        if not sizes or any(isinstance(h, bool) or not isinstance(h, int) or not 1 <= h <= 65536
                            for h in sizes):
            raise ValueError(f"hidden_sizes={sizes!r} must be one or more integers in [1, 65536]")
        check_range("actor_lr", self.actor_lr, 0.0, 1.0)
        check_range("critic_lr", self.critic_lr, 0.0, 1.0)
        check_range("batch_size", self.batch_size, 1, 1 << 20, integer=True)
        check_range("gamma", self.gamma, 0.0, 1.0)
        check_range("tau", self.tau, 0.0, 1.0)
        check_range("policy_noise", self.policy_noise, 0.0, 10.0)
        check_range("noise_clip", self.noise_clip, 0.0, 10.0)
        check_range("policy_delay", self.policy_delay, 1, 1000, integer=True)
        check_range("exploration_noise", self.exploration_noise, 0.0, 10.0)
        check_range("actor_init_scale", self.actor_init_scale, 0.0, 10.0)
        check_range("preact_penalty", self.preact_penalty, 0.0, 1e3)
        if self.obs_matmul not in ("auto", "float32", "bfloat16"):
            raise ValueError(f"obs_matmul={self.obs_matmul!r} must be one of: "
                             "auto, float32, bfloat16")

    @property
    def num_critics(self) -> int:
        """2 for TD3 (clipped double Q), 1 for DDPG."""
        return 2 if self.algo == "td3" else 1

    @property
    def smoothing(self) -> bool:
        """Whether target actions get clipped Gaussian noise (TD3 only)."""
        return self.algo == "td3"

    @property
    def delay(self) -> int:
        """Critic updates per actor update: policy_delay for TD3, 1 for DDPG."""
        return self.policy_delay if self.algo == "td3" else 1


BF16_MIN_OBS_DIM = 256
"""auto picks bfloat16 only from this observation size on: below it the casts cost more
than the matrix units save (measured crossover here: about 128 dims)."""


def obs_dtype(cfg: TD3Config, device: torch.device | str, obs_dim: int) -> torch.dtype:
    """The dtype of the observation-side matmuls that ``cfg.obs_matmul`` asks for here."""
    if cfg.obs_matmul != "auto":
        return getattr(torch, cfg.obs_matmul)
    if obs_dim < BF16_MIN_OBS_DIM:
        return torch.float32
    if torch.device(device).type == "cuda":
        return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float32
    amx = getattr(torch.cpu, "_is_amx_tile_supported", lambda: False)
    return torch.bfloat16 if amx() else torch.float32


BF16_MIN_ROWS = 32
"""Smallest batch for which the input layers use bfloat16 (when that is asked for)."""


class InputLayer(nn.Module):
    """An input layer x @ W (+ b), W stored (in, out), computed in ``dtype``.

    With bfloat16 the matmul runs on the chip's matrix units (x86 AMX: about 5x float32
    here); the weights stay float32 (the optimiser's master copy), the output is float32
    and autograd casts the gradient back. ``cols`` keeps only the first output columns.
    Batches under BF16_MIN_ROWS (acting on one observation) run in float32: casting the
    weights would cost more than the matmul.
    """

    def __init__(self, fan_in: int, fan_out: int, bound: float, bias: bool = True,
                 dtype: torch.dtype = torch.float32) -> None:
        super().__init__()
        self.dtype = dtype
        self.weight = nn.Parameter(torch.empty(fan_in, fan_out).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(fan_out).uniform_(-bound, bound)) if bias else None

    def forward(self, x: torch.Tensor, cols: int | None = None) -> torch.Tensor:
        w, b = self.weight, self.bias
        if cols is not None and cols != w.shape[1]:
            w, b = w[:, :cols], None if b is None else b[:cols]
        if self.dtype == torch.float32 or x.shape[0] < BF16_MIN_ROWS:
            x = x.float()
            return x @ w if b is None else torch.addmm(b, x, w)
        out = (x.to(self.dtype) @ w.to(self.dtype)).float()
        return out if b is None else out + b


def _rows(p: torch.Tensor, rows: int) -> torch.Tensor:
    """The first ``rows`` rows of p; p itself when that is all of it (no slice backward)."""
    return p if rows == p.shape[0] else p[:rows]


class Actor(nn.Module):
    """Deterministic policy: obs -> ReLU MLP -> tanh -> action in [-1, 1]^act_dim."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...],
                 init_scale: float = 3e-3, dtype: torch.dtype = torch.float32) -> None:
        super().__init__()
        self.obs_layer = InputLayer(obs_dim, hidden[0], 1.0 / math.sqrt(obs_dim), dtype=dtype)
        layers: list[nn.Module] = [nn.ReLU()]
        for fan_in, fan_out in zip(hidden, hidden[1:]):
            layers += [nn.Linear(fan_in, fan_out), nn.ReLU()]
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(hidden[-1], act_dim)
        nn.init.uniform_(self.head.weight, -init_scale, init_scale)
        nn.init.uniform_(self.head.bias, -init_scale, init_scale)

    def preact(self, obs: torch.Tensor) -> torch.Tensor:
        """The action before tanh (watched for saturation, penalised by preact_penalty)."""
        return self.head(self.body(self.obs_layer(obs)))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.preact(obs))


class Critics(nn.Module):
    """``num`` independent Q(s, a) ReLU MLPs with stacked weights.

    The first layer of all heads is one matmul over the observation (split from the small
    action part, so the actor's gradient never touches the big obs weights); the other
    layers are one ``torch.baddbmm`` each. ``forward`` returns Q of shape (heads, batch).
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], num: int,
                 dtype: torch.dtype = torch.float32) -> None:
        super().__init__()
        self.num, self.width = num, hidden[0]
        bound = 1.0 / math.sqrt(obs_dim + act_dim)  # nn.Linear's default init
        self.obs_layer = InputLayer(obs_dim, num * hidden[0], bound, bias=False, dtype=dtype)
        self.act_layer = InputLayer(act_dim, num * hidden[0], bound)
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in zip(hidden, (*hidden[1:], 1)):
            bound = 1.0 / math.sqrt(fan_in)
            w = torch.empty(num, fan_in, fan_out).uniform_(-bound, bound)
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(torch.empty(num, 1, fan_out).uniform_(-bound, bound)))

    def forward(self, obs: torch.Tensor, action: torch.Tensor,
                heads: int | None = None) -> torch.Tensor:
        """Q values of the first ``heads`` critics (all by default), shape (heads, batch)."""
        k = self.num if heads is None else heads
        rows = k * self.width
        x = self.obs_layer(obs, rows) + self.act_layer(action, rows)
        x = x.relu().view(-1, k, self.width).transpose(0, 1)  # (heads, batch, width)
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = torch.baddbmm(_rows(b, k), x, _rows(w, k))
            if i < len(self.weights) - 1:
                x = x.relu()
        return x.squeeze(-1)


@dataclass
class Networks:
    """The online networks and their slowly-following target copies."""

    actor: Actor
    critic: Critics
    actor_target: Actor
    critic_target: Critics


@dataclass
class Optimisers:
    """One Adam per online network."""

    actor: torch.optim.Optimizer
    critic: torch.optim.Optimizer


class Batch(NamedTuple):
    """A minibatch of transitions; ``terminated`` is 1.0 where the episode truly ended."""

    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_obs: torch.Tensor
    terminated: torch.Tensor


def to_batch(arrays: Sequence[Any], device: torch.device | str, dtype: torch.dtype) -> Batch:
    """Replay arrays (obs, action, reward, next_obs, terminated) as tensors on ``device``;
    the observations are cast once here to the obs-matmul dtype (not once per layer)."""
    obs, action, reward, next_obs, terminated = (torch.from_numpy(a).to(device, non_blocking=True)
                                                 for a in arrays)
    return Batch(obs.to(dtype), action, reward, next_obs.to(dtype), terminated)


def make_networks(obs_dim: int, act_dim: int, cfg: TD3Config,
                  device: torch.device | str = "cpu") -> Networks:
    """Fresh online networks and targets that start as exact copies."""
    hidden, dtype = tuple(cfg.hidden_sizes), obs_dtype(cfg, device, obs_dim)
    actor = Actor(obs_dim, act_dim, hidden, cfg.actor_init_scale, dtype).to(device)
    critic = Critics(obs_dim, act_dim, hidden, cfg.num_critics, dtype).to(device)
    actor_target, critic_target = copy.deepcopy(actor), copy.deepcopy(critic)
    actor_target.requires_grad_(False)
    critic_target.requires_grad_(False)
    return Networks(actor, critic, actor_target, critic_target)


def make_optimisers(nets: Networks, cfg: TD3Config) -> Optimisers:
    """Adam for the actor and for all critic heads (their weights are one set of tensors)."""
    return Optimisers(torch.optim.Adam(nets.actor.parameters(), lr=cfg.actor_lr, fused=True),
                      torch.optim.Adam(nets.critic.parameters(), lr=cfg.critic_lr, fused=True))


@torch.no_grad()
def polyak_update(target: Iterable[torch.Tensor], online: Iterable[torch.Tensor],
                  tau: float) -> None:
    """target <- target + tau * (online - target), in place, for each pair of tensors."""
    torch._foreach_lerp_(list(target), list(online), tau)


@contextlib.contextmanager
def frozen(module: nn.Module) -> Iterator[None]:
    """Let gradients flow through ``module`` to its inputs without filling its own .grad."""
    module.requires_grad_(False)
    try:
        yield
    finally:
        module.requires_grad_(True)


def _minimise(opt: torch.optim.Optimizer, loss: torch.Tensor) -> None:
    opt.zero_grad(set_to_none=True)
    loss.backward()
    opt.step()


def td3_update(nets: Networks, opts: Optimisers, batch: Batch, step: int,
               cfg: TD3Config) -> dict[str, torch.Tensor]:
    """One TD3 update (DDPG when ``cfg.algo == "ddpg"``); ``step`` counts updates from 1.

    Critics: regress every head on y = r + gamma (1 - terminated) min_i Q'_i(s', a'), with
    a' = clip(pi'(s') + clip(N(0, policy_noise), +-noise_clip), -1, 1). Every ``delay``-th
    step the actor ascends Q_1(s, pi(s)) and the targets move towards the online nets.
    Returns detached tensors (no device sync): losses, the mean Q and the targets y.
    """
    with torch.no_grad():
        next_action = nets.actor_target(batch.next_obs)
        if cfg.smoothing:
            noise = torch.randn_like(next_action).mul_(cfg.policy_noise)
            noise.clamp_(-cfg.noise_clip, cfg.noise_clip)
            next_action = (next_action + noise).clamp_(-1.0, 1.0)
        next_q = nets.critic_target(batch.next_obs, next_action).amin(dim=0)
        target = batch.reward + cfg.gamma * (1.0 - batch.terminated) * next_q
    q = nets.critic(batch.obs, batch.action)  # (heads, batch)
    critic_loss = (q - target).square().mean(dim=1).sum()
    _minimise(opts.critic, critic_loss)
    out = {"critic_loss": critic_loss.detach(), "q": q.detach().mean(), "target": target}

    if step % cfg.delay == 0:
        preact = nets.actor.preact(batch.obs)
        with frozen(nets.critic):
            q1 = nets.critic(batch.obs, torch.tanh(preact), heads=1)[0]
        actor_loss = -q1.mean() + cfg.preact_penalty * preact.square().mean()
        _minimise(opts.actor, actor_loss)
        polyak_update(nets.actor_target.parameters(), nets.actor.parameters(), cfg.tau)
        polyak_update(nets.critic_target.parameters(), nets.critic.parameters(), cfg.tau)
        out["actor_loss"] = actor_loss.detach()
        out["preact_abs"] = preact.detach().abs().mean()
    return out
