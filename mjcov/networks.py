"""The actor and the batched critics: ReLU MLPs whose big observation-side first layer
can run in bfloat16 on matrix units, each optionally behind a small CNN over the
observation's map crops (mjcov.agent builds and updates them)."""

from __future__ import annotations

import math

import torch
from torch import nn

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


class MapEncoder(nn.Module):
    """A small CNN over the egocentric map crops of a flat observation; the other parts
    pass through unchanged. The crops, ``maps`` = (start, stop, (scales, kinds, h, w)) of
    the observation layout, are stacked as scales * kinds image channels: a 3x3 ReLU
    convolution, a 3x3 one of stride 2, flattened. ``out_dim``: the numbers it outputs."""

    def __init__(self, maps: tuple[int, int, tuple[int, ...]], obs_dim: int,
                 channels: int) -> None:
        super().__init__()
        start, stop, shape = maps
        if len(shape) != 4 or stop - start != math.prod(shape) or not 0 <= start < stop <= obs_dim:
            raise ValueError(f"maps={maps!r} must be (start, stop, (scales, kinds, h, w)) "
                             f"with stop - start their product, within the {obs_dim} obs dims")
        scales, kinds, h, w = shape
        self.start, self.stop, self.image = start, stop, (scales * kinds, h, w)
        self.conv = nn.Sequential(
            nn.Conv2d(scales * kinds, channels, 3, padding=1), nn.ReLU(),
            nn.Conv2d(channels, channels, 3, stride=2, padding=1), nn.ReLU(), nn.Flatten())
        self.out_dim = obs_dim - (stop - start) + channels * ((h + 1) // 2) * ((w + 1) // 2)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        obs = obs.float()
        crops = self.conv(obs[:, self.start:self.stop].reshape(-1, *self.image))
        return torch.cat([obs[:, :self.start], crops, obs[:, self.stop:]], dim=1)


def _encoded_width(encoder: MapEncoder | None, obs_dim: int) -> tuple[nn.Module, int]:
    """The module in front of a network's first layer (``encoder``, or nothing) and the
    width that layer then takes."""
    if encoder is None:
        return nn.Identity(), obs_dim
    return encoder, encoder.out_dim


def _rows(p: torch.Tensor, rows: int) -> torch.Tensor:
    """The first ``rows`` rows of p; p itself when that is all of it (no slice backward)."""
    return p if rows == p.shape[0] else p[:rows]


class Actor(nn.Module):
    """Deterministic policy: obs -> (map encoder) -> ReLU MLP -> tanh -> action in
    [-1, 1]^act_dim."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...],
                 init_scale: float = 3e-3, dtype: torch.dtype = torch.float32,
                 encoder: MapEncoder | None = None) -> None:
        super().__init__()
        self.encoder, fan_in = _encoded_width(encoder, obs_dim)
        self.obs_layer = InputLayer(fan_in, hidden[0], 1.0 / math.sqrt(fan_in), dtype=dtype)
        layers: list[nn.Module] = [nn.ReLU()]
        for fan_in, fan_out in zip(hidden, hidden[1:]):
            layers += [nn.Linear(fan_in, fan_out), nn.ReLU()]
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(hidden[-1], act_dim)
        nn.init.uniform_(self.head.weight, -init_scale, init_scale)
        nn.init.uniform_(self.head.bias, -init_scale, init_scale)

    def preact(self, obs: torch.Tensor) -> torch.Tensor:
        """The action before tanh (watched for saturation, penalised by preact_penalty)."""
        return self.head(self.body(self.obs_layer(self.encoder(obs))))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.preact(obs))


class Critics(nn.Module):
    """``num`` independent Q(s, a) ReLU MLPs with stacked weights.

    The first layer of all heads is one matmul over the observation (split from the small
    action part, so the actor's gradient never touches the big obs weights); the other
    layers are one ``torch.baddbmm`` each. ``layer_norm``: each hidden layer is normalised
    (with a learned gain and offset per head) before its ReLU. ``forward`` returns Q of
    shape (heads, batch). ``encoder``: a MapEncoder in front, shared by the heads.
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], num: int,
                 dtype: torch.dtype = torch.float32, layer_norm: bool = False,
                 encoder: MapEncoder | None = None) -> None:
        super().__init__()
        self.num, self.width = num, hidden[0]
        self.encoder, fan_in = _encoded_width(encoder, obs_dim)
        bound = 1.0 / math.sqrt(fan_in + act_dim)  # nn.Linear's default init
        self.obs_layer = InputLayer(fan_in, num * hidden[0], bound, bias=False, dtype=dtype)
        self.act_layer = InputLayer(act_dim, num * hidden[0], bound)
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in zip(hidden, (*hidden[1:], 1)):
            bound = 1.0 / math.sqrt(fan_in)
            w = torch.empty(num, fan_in, fan_out).uniform_(-bound, bound)
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(torch.empty(num, 1, fan_out).uniform_(-bound, bound)))
        # Layer norm's learned gain and offset, per head and hidden layer (none: no norm).
        self.norm_gains = nn.ParameterList(
            [nn.Parameter(torch.ones(num, 1, h)) for h in hidden] if layer_norm else [])
        self.norm_offsets = nn.ParameterList(
            [nn.Parameter(torch.zeros(num, 1, h)) for h in hidden] if layer_norm else [])

    def forward(self, obs: torch.Tensor, action: torch.Tensor,
                heads: int | None = None) -> torch.Tensor:
        """Q values of the first ``heads`` critics (all by default), shape (heads, batch)."""
        k = self.num if heads is None else heads
        rows = k * self.width
        x = self.obs_layer(self.encoder(obs), rows) + self.act_layer(action, rows)
        x = self._activate(x.view(-1, k, self.width).transpose(0, 1), 0, k)  # (heads, batch, w)
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = torch.baddbmm(_rows(b, k), x, _rows(w, k))
            if i < len(self.weights) - 1:
                x = self._activate(x, i + 1, k)
        return x.squeeze(-1)

    def _activate(self, x: torch.Tensor, layer: int, heads: int) -> torch.Tensor:
        """ReLU of hidden layer ``layer`` (heads, batch, width), layer-normed first if asked."""
        if self.norm_gains:
            x = nn.functional.layer_norm(x, x.shape[-1:])
            x = torch.addcmul(_rows(self.norm_offsets[layer], heads), x,
                              _rows(self.norm_gains[layer], heads))
        return x.relu()
