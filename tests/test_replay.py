"""The replay ring buffer: storage, sampling, the memory check, state round trips."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mjcov.replay import ReplayBuffer, available_memory, transition_bytes


def filled(capacity: int, n: int, obs_dim: int = 3) -> ReplayBuffer:
    """A buffer that received transitions 0..n-1 (obs = i, reward = i)."""
    buf = ReplayBuffer(capacity, obs_dim, 2)
    for i in range(n):
        buf.add(np.full(obs_dim, i), np.array([i, -i]), float(i), np.full(obs_dim, i + 1),
                i % 4 == 3)
    return buf


def test_preallocated_float32_and_nbytes() -> None:
    buf = ReplayBuffer(10, 5, 2)
    fields = ("obs", "next_obs", "action", "reward", "terminated")
    assert all(getattr(buf, f).dtype == np.float32 for f in fields)
    assert buf.nbytes == 10 * transition_bytes(5, 2) == 10 * 4 * (2 * 5 + 2 + 2)
    assert len(buf) == 0


def test_ring_overwrites_the_oldest() -> None:
    buf = filled(3, 5)
    assert len(buf) == 3 and buf.pos == 2
    assert sorted(buf.reward.tolist()) == [2.0, 3.0, 4.0]
    assert buf.terminated[buf.reward == 3.0].item() == 1.0


def test_sample_is_uniform_consistent_and_seeded() -> None:
    buf = filled(100, 50)
    obs, action, reward, next_obs, term = buf.sample(4000, np.random.default_rng(0))
    assert obs.shape == (4000, 3) and action.shape == (4000, 2) and reward.shape == (4000,)
    np.testing.assert_array_equal(obs[:, 0], reward)  # rows stay aligned across fields
    np.testing.assert_array_equal(next_obs[:, 0], reward + 1)
    np.testing.assert_array_equal(term, (reward % 4 == 3).astype(np.float32))
    assert reward.max() == 49 and reward.min() == 0  # only filled slots
    counts = np.bincount(reward.astype(int), minlength=50)
    assert counts.min() > 40  # 80 expected per slot
    again = buf.sample(4000, np.random.default_rng(0))[2]
    np.testing.assert_array_equal(again, reward)


def test_sampling_an_empty_buffer_is_an_error() -> None:
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(4, 2, 1).sample(2, np.random.default_rng(0))


def test_a_capacity_that_does_not_fit_is_refused_with_one_line() -> None:
    with pytest.raises(ValueError) as e:
        ReplayBuffer(1_000_000, 2070, 2, memory_limit=1 << 30)
    msg = str(e.value)
    assert "1000000" in msg and "1.0 GiB" in msg and "\n" not in msg
    assert f"use at most {(1 << 30) // transition_bytes(2070, 2)}" in msg


def test_the_real_memory_limit_applies_by_default() -> None:
    avail = available_memory()
    if avail is None:
        pytest.skip("no /proc/meminfo here")
    capacity = avail // transition_bytes(1000, 2) + 1
    with pytest.raises(ValueError, match=str(capacity)):
        ReplayBuffer(int(capacity), 1000, 2)


def test_available_memory_reads_meminfo(tmp_path: Path) -> None:
    fake = tmp_path / "meminfo"
    fake.write_text("MemTotal:       1000 kB\nMemAvailable:    512 kB\n")
    assert available_memory(fake) == 512 * 1024
    assert available_memory(tmp_path / "missing") is None


@pytest.mark.parametrize("bad", [0, -5, 2.5, True])
def test_bad_capacity(bad: object) -> None:
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(bad, 3, 2)  # type: ignore[arg-type]


@pytest.mark.parametrize("n", [3, 7])
def test_state_dict_round_trip_keeps_order(n: int) -> None:
    buf = filled(5, n)
    copy = ReplayBuffer(5, 3, 2)
    copy.load_state_dict(buf.state_dict())
    assert len(copy) == len(buf)
    newest_first = sorted(buf.reward.tolist()[: len(buf)])
    assert sorted(copy.reward[: len(copy)].tolist()) == newest_first
    copy.add(np.zeros(3), np.zeros(2), 99.0, np.zeros(3), False)  # overwrites the oldest
    assert min(copy.reward[: len(copy)]) == (0.0 if n < 5 else max(n - 4, 0))


def test_loading_into_a_smaller_buffer_keeps_the_newest() -> None:
    small = ReplayBuffer(2, 3, 2)
    small.load_state_dict(filled(5, 7).state_dict())
    assert sorted(small.reward.tolist()) == [5.0, 6.0]


def test_replay_does_not_import_torch() -> None:
    code = "import sys, mjcov.replay; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
