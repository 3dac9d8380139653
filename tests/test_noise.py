"""Exploration noise: independent by default, correlated with the asked rho and std."""

from __future__ import annotations

import numpy as np
import pytest

from mjcov.noise import ExplorationNoise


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
