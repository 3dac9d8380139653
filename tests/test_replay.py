"""The replay ring buffer: storage, sampling, the memory check, state round trips."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mjcov.replay import NStepWriter, ReplayBuffer, available_memory, transition_bytes


def filled(capacity: int, n: int, obs_dim: int = 3) -> ReplayBuffer:
    """A buffer that received transitions 0..n-1 (obs = i, reward = i)."""
    buf = ReplayBuffer(capacity, obs_dim, 2)
    for i in range(n):
        buf.add(np.full(obs_dim, i), np.array([i, -i]), float(i), np.full(obs_dim, i + 1),
                i % 4 == 3)
    return buf


def test_preallocated_float32_and_nbytes() -> None:
    buf = ReplayBuffer(10, 5, 2)
    fields = ("obs", "next_obs", "action", "reward", "terminated", "steps")
    assert all(getattr(buf, f).dtype == np.float32 for f in fields)
    assert buf.nbytes == 10 * transition_bytes(5, 2) == 10 * 4 * (2 * 5 + 2 + 3)
    assert len(buf) == 0


def test_ring_overwrites_the_oldest() -> None:
    buf = filled(3, 5)
    assert len(buf) == 3 and buf.pos == 2
    assert sorted(buf.reward.tolist()) == [2.0, 3.0, 4.0]
    assert buf.terminated[buf.reward == 3.0].item() == 1.0


def test_sample_is_uniform_consistent_and_seeded() -> None:
    buf = filled(100, 50)
    obs, action, reward, next_obs, term, steps = buf.sample(4000, np.random.default_rng(0))
    assert (steps == 1).all()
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


def written(n: int, rewards: list[float], ends: dict[int, str], gamma: float = 0.5
            ) -> ReplayBuffer:
    """Steps t = 0.. with obs t, next_obs t + 1, reward rewards[t]; ends: t -> 'term'/'trunc'."""
    buf = ReplayBuffer(50, 1, 1)
    writer = NStepWriter(buf, n, gamma)
    for t, r in enumerate(rewards):
        end = ends.get(t)
        writer.add(np.array([t]), np.array([t]), r, np.array([t + 1]), end == "term",
                   end == "trunc")
    return buf


def rows(buf: ReplayBuffer) -> list[tuple[float, ...]]:
    return [(buf.obs[i, 0], buf.reward[i], buf.next_obs[i, 0], buf.terminated[i], buf.steps[i])
            for i in range(len(buf))]


def test_n_step_sums_discounted_rewards_and_flushes_at_the_end() -> None:
    # gamma 0.5, n 3, rewards 1, 2, 4, 8 then termination at t = 3:
    # t0: 1 + 0.5*2 + 0.25*4 = 3 -> s3; t1: 2 + 2 + 2 = 6 -> s4 (terminated), t2: 4 + 4 = 8,
    # t3: 8, each with the steps they sum.
    buf = written(3, [1.0, 2.0, 4.0, 8.0], {3: "term"})
    assert rows(buf) == [(0, 3.0, 3, 0, 3), (1, 6.0, 4, 1, 3), (2, 8.0, 4, 1, 2),
                         (3, 8.0, 4, 1, 1)]


def test_n_step_truncation_keeps_the_bootstrap_and_episodes_do_not_mix() -> None:
    buf = written(3, [1.0, 1.0, 1.0, 1.0], {1: "trunc"})  # episode 1: t0, t1; then t2, t3
    assert rows(buf) == [(0, 1.5, 2, 0, 2), (1, 1.0, 2, 0, 1)]  # t2, t3 still wait
    assert len(buf) == 2


def test_one_step_writer_stores_each_transition_as_it_comes() -> None:
    buf = written(1, [1.0, 2.0], {})
    assert rows(buf) == [(0, 1.0, 1, 0, 1), (1, 2.0, 2, 0, 1)]


def test_n_step_writer_copies_obs_that_the_caller_reuses() -> None:
    buf = ReplayBuffer(10, 1, 1)
    writer, obs = NStepWriter(buf, 2, 1.0), np.zeros(1)
    for t in range(3):
        obs[0] = t  # the same array, changed in place
        writer.add(obs, np.zeros(1), 1.0, obs + 1, False, False)
    assert buf.obs[:2, 0].tolist() == [0.0, 1.0]


def test_replay_saved_before_n_step_loads_as_one_step() -> None:
    old = {k: v for k, v in filled(8, 5).state_dict().items() if k != "steps"}
    buf = ReplayBuffer(8, 3, 2)
    buf.load_state_dict(old)
    assert len(buf) == 5 and (buf.steps[:5] == 1).all()


@pytest.mark.parametrize("n", [0, -1, 1.5, True])
def test_bad_n_step_is_refused(n: object) -> None:
    with pytest.raises(ValueError, match="n_step"):
        NStepWriter(ReplayBuffer(4, 1, 1), n, 0.9)  # type: ignore[arg-type]
