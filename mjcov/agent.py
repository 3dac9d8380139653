"""TD3 (and its DDPG ablation): its configuration and one readable update.

Actions live in [-1, 1]^act_dim (the actor ends in tanh); the trainer rescales them to the
env's bounds. DDPG is the same code with one critic, no target smoothing and no delay.
The networks themselves are in mjcov.networks.
"""

from __future__ import annotations

import contextlib
import copy
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Literal, NamedTuple

import torch
from torch import nn

from mjcov.config import check_range
from mjcov.networks import Actor, Critics, MapEncoder
from mjcov.observation import Layout
from mjcov.replay import available_memory, format_bytes


@dataclass(frozen=True)
class TD3Config:
    """TD3 / DDPG hyperparameters; defaults follow Fujimoto et al.'s reference TD3."""

    algo: Literal["td3", "ddpg"] = "td3"
    """td3: twin critics, target smoothing, delayed actor; ddpg: one critic, none of those."""
    hidden_sizes: tuple[int, ...] = (256, 256)
    """Widths of the ReLU hidden layers of the actor and of each critic."""
    critic_layer_norm: bool = False
    """Layer normalisation before each ReLU of the critics (per head, learned gain and
    offset; Ball et al. 2023, Nauman et al. 2024: it bounds Q's growth off the data);
    the actor is unchanged, so policy files are the same either way."""
    map_conv_channels: int = 0
    """Channels of a small CNN in front of the actor and of the critics (one each) over the
    observation's map crops (mjcov.networks.MapEncoder); 0: none, the crops go straight
    into the MLPs."""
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
    noise_correlation: float = 0.0
    """Step-to-step correlation rho of the exploration noise (AR(1), the same std; see
    mjcov.noise); 0: independent noise (Fujimoto's); 0.9: swings of about 10 steps (1 s)."""
    stuck_steps: int = 0
    """While collecting: after this many steps in a row without new coverage, one uniform
    random action is held for burst_steps steps (mjcov.noise.StuckBursts); the burst's
    steps count towards the next. 0: off."""
    burst_steps: int = 10
    """How many steps a stuck burst holds its random action."""
    n_step: int = 1
    """Rewards summed per stored transition (n-step returns; the bootstrap is discounted by
    gamma ** n); 1: Fujimoto's one-step targets. A stop and resume drops the at most n-1
    steps still waiting for their rewards."""
    actor_init_scale: float = 3e-3
    """The actor's last layer starts in U(-s, s), so tanh starts far from saturation."""
    preact_penalty: float = 1e-3
    """Weight of mean(pre-tanh action^2) in the actor loss: pulls a saturated actor back."""
    preact_margin: float = 0.0
    """The penalty counts only the part of |pre-tanh action| beyond this margin, so a margin
    of 1.5 (tanh 0.905) fences off saturation without pulling actions towards zero; 0: the
    whole pre-tanh action (the penalty above)."""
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
        check_range("map_conv_channels", self.map_conv_channels, 0, 1024, integer=True)
        check_range("actor_lr", self.actor_lr, 0.0, 1.0)
        check_range("critic_lr", self.critic_lr, 0.0, 1.0)
        check_range("batch_size", self.batch_size, 1, 1 << 20, integer=True)
        check_range("gamma", self.gamma, 0.0, 1.0)
        check_range("tau", self.tau, 0.0, 1.0)
        check_range("policy_noise", self.policy_noise, 0.0, 10.0)
        check_range("noise_clip", self.noise_clip, 0.0, 10.0)
        check_range("policy_delay", self.policy_delay, 1, 1000, integer=True)
        check_range("exploration_noise", self.exploration_noise, 0.0, 10.0)
        check_range("noise_correlation", self.noise_correlation, 0.0, 0.999)
        check_range("n_step", self.n_step, 1, 100, integer=True)
        check_range("stuck_steps", self.stuck_steps, 0, 10**6, integer=True)
        check_range("burst_steps", self.burst_steps, 1, 10**6, integer=True)
        check_range("actor_init_scale", self.actor_init_scale, 0.0, 10.0)
        check_range("preact_penalty", self.preact_penalty, 0.0, 1e3)
        check_range("preact_margin", self.preact_margin, 0.0, 10.0)
        if self.obs_matmul not in ("auto", "float32", "bfloat16"):
            raise ValueError(f"obs_matmul={self.obs_matmul!r} must be one of: "
                             "auto, float32, bfloat16")

    @staticmethod
    def with_defaults(saved: dict[str, Any]) -> dict[str, Any]:
        """Saved settings (a checkpoint's) with every field added since they were written at
        its default: the value that run had."""
        return asdict(TD3Config()) | dict(saved)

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
    """The dtype of the observation-side matmuls that ``cfg.obs_matmul`` asks for here, for
    a first layer that takes ``obs_dim`` numbers."""
    if cfg.obs_matmul != "auto":
        return getattr(torch, cfg.obs_matmul)
    if obs_dim < BF16_MIN_OBS_DIM:
        return torch.float32
    if torch.device(device).type == "cuda":
        return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float32
    amx = getattr(torch.cpu, "_is_amx_tile_supported", lambda: False)
    return torch.bfloat16 if amx() else torch.float32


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
    """A minibatch of transitions; ``terminated`` is 1.0 where the episode truly ended;
    ``steps``: the rewards summed in ``reward`` (n-step returns), None for all ones."""

    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_obs: torch.Tensor
    terminated: torch.Tensor
    steps: torch.Tensor | None = None


def to_batch(arrays: Sequence[Any], device: torch.device | str, dtype: torch.dtype) -> Batch:
    """Replay arrays (obs, action, reward, next_obs, terminated[, steps]) as tensors on
    ``device``; the observations are cast once here to the obs-matmul dtype (not once per
    layer)."""
    obs, action, reward, next_obs, *rest = (torch.from_numpy(a).to(device, non_blocking=True)
                                            for a in arrays)
    return Batch(obs.to(dtype), action, reward, next_obs.to(dtype), *rest)


def map_encoder(obs_dim: int, cfg: TD3Config, layout: Layout | None) -> MapEncoder | None:
    """A fresh MapEncoder over the layout's "maps" when cfg asks for one, else None."""
    if not cfg.map_conv_channels:
        return None
    if layout is None or "maps" not in layout:
        parts = "no layout was given" if layout is None else f"its parts are {list(layout)}"
        raise ValueError(f"map_conv_channels={cfg.map_conv_channels} needs an observation "
                         f"with map crops; {parts}")
    return MapEncoder(layout["maps"], obs_dim, cfg.map_conv_channels)


def build_actor(obs_dim: int, act_dim: int, cfg: TD3Config, layout: Layout | None = None,
                dtype: torch.dtype = torch.float32,
                encoder: MapEncoder | None = None) -> Actor:
    """A fresh actor of cfg's shape, with its map encoder when cfg asks for one
    (``encoder``, made already, or a new one)."""
    if encoder is None:
        encoder = map_encoder(obs_dim, cfg, layout)
    return Actor(obs_dim, act_dim, tuple(cfg.hidden_sizes), cfg.actor_init_scale, dtype, encoder)


def learner_bytes(in_dim: int, act_dim: int, cfg: TD3Config) -> int:
    """About the memory the learner takes in float32: five copies of the actor's and the
    critics' weights (online, target, gradients, Adam's two moments). ``in_dim``: the width
    the first layers take (the observation, or what a map CNN makes of it; the CNN itself
    is small beside them and not counted)."""
    def weights(sizes: list[int]) -> int:
        return sum((a + 1) * b for a, b in zip(sizes, sizes[1:]))

    hidden = list(cfg.hidden_sizes)
    actor = weights([in_dim, *hidden, act_dim])
    critics = cfg.num_critics * weights([in_dim + act_dim, *hidden, 1])
    return 4 * 5 * (actor + critics)


def check_learner_fits(in_dim: int, act_dim: int, cfg: TD3Config,
                       limit: int | None = None) -> None:
    """ValueError if the learner needs more than ``limit`` bytes (default: MemAvailable),
    before torch tries to allocate it (learner_bytes)."""
    limit = available_memory() if limit is None else limit
    need = learner_bytes(in_dim, act_dim, cfg)
    if limit is not None and need > limit:
        raise ValueError(f"hidden_sizes={tuple(cfg.hidden_sizes)} needs about "
                         f"{format_bytes(need)} for the networks, their targets and Adam's "
                         f"moments, more than the {format_bytes(limit)} of memory available")


def make_networks(obs_dim: int, act_dim: int, cfg: TD3Config,
                  device: torch.device | str = "cpu", layout: Layout | None = None) -> Networks:
    """Fresh online networks and targets that start as exact copies; ``layout`` (the
    observation's) is needed only for a map encoder."""
    encoder = map_encoder(obs_dim, cfg, layout)  # made before the actor, as by build_actor
    width = obs_dim if encoder is None else encoder.out_dim  # what the first layer takes
    check_learner_fits(width, act_dim, cfg)
    dtype = obs_dtype(cfg, device, width)  # chosen for that width
    actor = build_actor(obs_dim, act_dim, cfg, layout, dtype, encoder).to(device)
    critic = Critics(obs_dim, act_dim, tuple(cfg.hidden_sizes), cfg.num_critics, dtype,
                     cfg.critic_layer_norm, map_encoder(obs_dim, cfg, layout)).to(device)
    actor_target, critic_target = copy.deepcopy(actor), copy.deepcopy(critic)
    actor_target.requires_grad_(False)
    critic_target.requires_grad_(False)
    return Networks(actor, critic, actor_target, critic_target)


def make_optimisers(nets: Networks, cfg: TD3Config) -> Optimisers:
    """Adam for the actor and for all critic heads (their weights are one set of tensors)."""
    return Optimisers(torch.optim.Adam(nets.actor.parameters(), lr=cfg.actor_lr, fused=True),
                      torch.optim.Adam(nets.critic.parameters(), lr=cfg.critic_lr, fused=True))


def preact_excess(preact: torch.Tensor, margin: float) -> torch.Tensor:
    """How far each pre-tanh action reaches beyond +-margin (0 inside); margin 0: itself."""
    if margin == 0.0:
        return preact
    return (preact.abs() - margin).clamp_min(0.0)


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

    Critics: regress every head on y = r + gamma^n (1 - terminated) min_i Q'_i(s', a'), with
    n = ``batch.steps`` (1 when None) and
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
        discount = cfg.gamma if batch.steps is None else torch.pow(cfg.gamma, batch.steps)
        target = batch.reward + discount * (1.0 - batch.terminated) * next_q
    q = nets.critic(batch.obs, batch.action)  # (heads, batch)
    critic_loss = (q - target).square().mean(dim=1).sum()
    _minimise(opts.critic, critic_loss)
    out = {"critic_loss": critic_loss.detach(), "q": q.detach().mean(), "target": target}

    if step % cfg.delay == 0:
        preact = nets.actor.preact(batch.obs)
        with frozen(nets.critic):
            q1 = nets.critic(batch.obs, torch.tanh(preact), heads=1)[0]
        excess = preact_excess(preact, cfg.preact_margin)
        actor_loss = -q1.mean() + cfg.preact_penalty * excess.square().mean()
        _minimise(opts.actor, actor_loss)
        polyak_update(nets.actor_target.parameters(), nets.actor.parameters(), cfg.tau)
        polyak_update(nets.critic_target.parameters(), nets.critic.parameters(), cfg.tau)
        out["actor_loss"] = actor_loss.detach()
        out["preact_abs"] = preact.detach().abs().mean()
    return out
