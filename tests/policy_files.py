"""Policy checkpoints the tests write themselves, so that none depends on which policy
assets/ ships."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import torch

import mjcov
from mjcov import checkpoint
from mjcov.agent import TD3Config
from mjcov.env import CoverageEnv
from mjcov.networks import Actor


def write_policy(path: Path, env_kwargs: dict[str, Any],
                 drive: tuple[float, float] = (0.9, 0.6), algo: str = "td3") -> Path:
    """A real mjcov checkpoint (the trainer's format) whose actor always outputs ``drive``.
    ``env_kwargs`` are stored as given: a setting left out reads as a checkpoint saved
    before that setting existed."""
    env = CoverageEnv(**env_kwargs)
    layout = {k: (a, b, list(s)) for k, (a, b, s) in env.obs_layout.items()}
    obs_dim = env.observation_space.shape[0]
    td3 = TD3Config(hidden_sizes=(8,), algo=algo)
    actor = Actor(obs_dim, 2, td3.hidden_sizes)
    with torch.no_grad():
        actor.head.weight.zero_()
        actor.head.bias.copy_(torch.atanh(torch.tensor(drive)))
    return checkpoint.save(path, {
        "mjcov_version": mjcov.__version__, "env_id": mjcov.ENV_ID, "env_kwargs": env_kwargs,
        "obs_dim": obs_dim, "act_dim": 2, "obs_layout": layout,
        "td3_config": dataclasses.asdict(td3), "networks": {"actor": actor.state_dict()},
        "optimisers": {}, "counters": {}, "rng": {}})
