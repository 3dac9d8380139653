"""Exploration noise: independent by default, correlated with the asked rho and std."""

from __future__ import annotations

import numpy as np
import pytest

from mjcov.noise import ExplorationNoise, StuckBursts


def test_zero_correlation_draws_what_fujimoto_s_gaussian_draws() -> None:
    noise = ExplorationNoise(2, 0.1, 0.0, np.random.default_rng(3))
    ref = np.random.default_rng(3)
    for _ in range(5):
        np.testing.assert_array_equal(noise(), ref.normal(0.0, 0.1, 2))


def test_correlated_noise_has_the_asked_std_and_lag_one_correlation() -> None:
    noise = ExplorationNoise(1, 0.3, 0.9, np.random.default_rng(0))
    x = np.array([noise()[0] for _ in range(200_000)])
    assert abs(x.std() - 0.3) < 0.01
    assert abs(np.corrcoef(x[:-1], x[1:])[0, 1] - 0.9) < 0.01


def test_the_recursion_by_hand() -> None:
    rng = np.random.default_rng(1)
    e = np.random.default_rng(1).standard_normal(3)
    noise = ExplorationNoise(1, 2.0, 0.6, rng)
    x0 = noise()[0]
    x1 = noise()[0]
    assert x0 == pytest.approx(2.0 * e[0])
    assert x1 == pytest.approx(0.6 * x0 + 0.8 * 2.0 * e[1])  # sqrt(1 - 0.36) = 0.8
    noise.reset()
    assert noise()[0] == pytest.approx(2.0 * e[2])  # a fresh start, no memory of x1


@pytest.mark.parametrize("rho", [-0.1, 1.0, 1.5])
def test_bad_correlation_is_refused(rho: float) -> None:
    with pytest.raises(ValueError, match=f"rho={rho}"):
        ExplorationNoise(2, 0.1, rho, np.random.default_rng(0))


def test_stuck_bursts_hold_one_random_action_after_a_stall() -> None:
    bursts, ref = StuckBursts(2, 3, 2, np.random.default_rng(5)), np.random.default_rng(5)
    for progressed in (False, False, True, False, False):  # progress resets the count
        bursts.observe(progressed)
        assert bursts() is None
    bursts.observe(False)  # the third step in a row without progress
    first = bursts()
    np.testing.assert_array_equal(first, ref.uniform(-1.0, 1.0, 2))
    bursts.observe(False)
    np.testing.assert_array_equal(bursts(), first)  # held for length = 2 steps
    bursts.observe(False)
    assert bursts() is None  # the count started again at the burst
    bursts.reset()
    for _ in range(2):
        bursts.observe(False)
        assert bursts() is None


def test_stuck_bursts_off_never_draw() -> None:
    rng = np.random.default_rng(1)
    bursts, state = StuckBursts(2, 0, 10, rng), rng.bit_generator.state
    for _ in range(50):
        bursts.observe(False)
        assert bursts() is None
    assert rng.bit_generator.state == state
