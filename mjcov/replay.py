"""A preallocated float32 ring buffer of transitions (pure numpy: no torch here).

Capacity is checked against the machine's available memory before anything is allocated,
so a buffer that cannot fit fails at start with a one-line error, not in the middle of a
run when its pages are first touched.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np

MEMINFO = Path("/proc/meminfo")
"""Where Linux reports MemAvailable."""
FIELDS = ("obs", "action", "reward", "next_obs", "terminated", "steps")
"""The stored arrays, in the order ``sample`` returns them. ``steps`` is how many rewards
``reward`` sums (n-step returns; 1 for a plain transition): the bootstrap is discounted
by gamma ** steps."""


def available_memory(meminfo: Path = MEMINFO) -> int | None:
    """MemAvailable in bytes, or None where the kernel does not report it."""
    try:
        for line in meminfo.read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def format_bytes(n: float) -> str:
    """Human-readable size: 1.5 GiB, 320.0 MiB, ..."""
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024:
            return f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} TiB"


def transition_bytes(obs_dim: int, act_dim: int) -> int:
    """Bytes one stored transition takes (obs, next_obs, action, reward, flag, steps;
    float32)."""
    return 4 * (2 * obs_dim + act_dim + 3)


class ReplayBuffer:
    """Uniform-sampling ring buffer: once full, the oldest transition is overwritten."""

    def __init__(self, capacity: int, obs_dim: int, act_dim: int,
                 memory_limit: int | None = None) -> None:
        """``memory_limit`` in bytes (default: MemAvailable); a bigger buffer is refused."""
        if isinstance(capacity, bool) or not isinstance(capacity, int) or capacity < 1:
            raise ValueError(f"buffer capacity={capacity!r} must be a positive integer")
        need = capacity * transition_bytes(obs_dim, act_dim)
        limit = available_memory() if memory_limit is None else memory_limit
        if limit is not None and need > limit:
            fits = limit // transition_bytes(obs_dim, act_dim)
            raise ValueError(f"replay buffer capacity {capacity} needs {format_bytes(need)}, "
                             f"more than the {format_bytes(limit)} of memory available: "
                             f"use at most {fits}")
        self.capacity, self.obs_dim, self.act_dim = capacity, obs_dim, act_dim
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.action = np.zeros((capacity, act_dim), np.float32)
        self.reward = np.zeros(capacity, np.float32)
        self.terminated = np.zeros(capacity, np.float32)
        self.steps = np.zeros(capacity, np.float32)
        self.pos = 0
        """Index the next transition is written to."""
        self.size = 0
        """Number of stored transitions (at most capacity)."""

    @property
    def nbytes(self) -> int:
        """Bytes held by the preallocated arrays."""
        return sum(getattr(self, f).nbytes for f in FIELDS)

    def __len__(self) -> int:
        return self.size

    def add(self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray,
            terminated: bool, steps: int = 1) -> None:
        """Store one transition; ``terminated`` only for true ends, never for time limits;
        ``steps``: the number of rewards summed in ``reward``."""
        i = self.pos
        self.obs[i] = obs
        self.action[i] = action
        self.reward[i] = reward
        self.next_obs[i] = next_obs
        self.terminated[i] = float(terminated)
        self.steps[i] = steps
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
        """(obs, action, reward, next_obs, terminated, steps), drawn uniformly with
        replacement."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        return tuple(getattr(self, f)[idx] for f in FIELDS)  # fancy indexing: 2x np.take(out=)

    def state_dict(self) -> dict[str, np.ndarray]:
        """The stored transitions (only the filled part) and the write position."""
        state = {f: getattr(self, f)[: self.size] for f in FIELDS}
        state["pos"] = np.array(self.pos, np.int64)
        state["capacity"] = np.array(self.capacity, np.int64)
        return state

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore from ``state_dict()``; keeps the newest transitions if capacity shrank."""
        size = len(state["reward"])
        if "steps" not in state:  # saved before n-step returns: every transition is 1-step
            state = dict(state, steps=np.ones(size, np.float32))
        for f in FIELDS:
            if state[f].shape[1:] != getattr(self, f).shape[1:]:
                raise ValueError(f"replay field {f!r} has shape {state[f].shape[1:]}, "
                                 f"expected {getattr(self, f).shape[1:]}")
        # Oldest first: the saved ring starts at pos once it has wrapped.
        pos, cap = int(state["pos"]), int(state["capacity"])
        order = np.arange(size) if size < cap else (np.arange(size) + pos) % size
        keep = order[-self.capacity:]
        for f in FIELDS:
            getattr(self, f)[: len(keep)] = state[f][keep]
        self.size = len(keep)
        self.pos = self.size % self.capacity


class NStepWriter:
    """Writes n-step transitions of one env into a buffer (n = 1: each step as it comes).

    Each stored transition starts at s_t with a_t and holds r_t + gamma r_{t+1} + ... +
    gamma^(m-1) r_{t+m-1}, the state s_{t+m} and whether the episode truly ended there,
    with m = n, or fewer at the end of an episode (all pending steps are written then).
    Truncation (a time limit) ends the sum but leaves the bootstrap on.
    """

    def __init__(self, buffer: ReplayBuffer, n: int, gamma: float) -> None:
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"n_step={n!r} must be a positive integer")
        self.buffer, self.n, self.gamma = buffer, n, gamma
        self.pending: deque[tuple[np.ndarray, np.ndarray, float]] = deque()

    def add(self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray,
            terminated: bool, truncated: bool) -> None:
        """One env step; ``obs`` is copied when it must wait for later rewards."""
        if self.n == 1:
            self.buffer.add(obs, action, reward, next_obs, terminated)
            return
        self.pending.append((np.array(obs, copy=True), np.array(action, copy=True), reward))
        if len(self.pending) == self.n:
            self._write_oldest(next_obs, terminated)
        if terminated or truncated:
            while self.pending:
                self._write_oldest(next_obs, terminated)

    def _write_oldest(self, next_obs: np.ndarray, terminated: bool) -> None:
        ret = 0.0
        for _, _, r in reversed(self.pending):
            ret = r + self.gamma * ret
        obs, action, _ = self.pending.popleft()
        self.buffer.add(obs, action, ret, next_obs, terminated, steps=len(self.pending) + 1)
