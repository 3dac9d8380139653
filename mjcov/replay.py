"""A preallocated float32 ring buffer of transitions (pure numpy: no torch here).

Capacity is checked against the machine's available memory before anything is allocated,
so a buffer that cannot fit fails at start with a one-line error, not in the middle of a
run when its pages are first touched.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

MEMINFO = Path("/proc/meminfo")
"""Where Linux reports MemAvailable."""
FIELDS = ("obs", "action", "reward", "next_obs", "terminated")
"""The stored arrays, in the order ``sample`` returns them."""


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
    """Bytes one stored transition takes (obs, next_obs, action, reward, flag; float32)."""
    return 4 * (2 * obs_dim + act_dim + 2)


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
            terminated: bool) -> None:
        """Store one transition; ``terminated`` only for true ends, never for time limits."""
        i = self.pos
        self.obs[i] = obs
        self.action[i] = action
        self.reward[i] = reward
        self.next_obs[i] = next_obs
        self.terminated[i] = float(terminated)
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
        """(obs, action, reward, next_obs, terminated), drawn uniformly with replacement."""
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
