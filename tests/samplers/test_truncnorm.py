"""The exact truncated normal: inside the box, and distributed like scipy's truncnorm."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from pipeline.samplers.truncnorm import truncnorm_from_uniform, truncnorm_sample

# (mean, std, low, high): inside, at the edges, tiny std, and intervals deep in either tail
CASES = [
    (0.5, 0.2, 0.0, 1.0),
    (0.0, 0.3, 0.0, 1.0),
    (1.0, 1e-4, 0.0, 1.0),
    (0.3, 5.0, 0.0, 1.0),
    (0.0, 1.0, 5.0, 6.0),  # upper tail
    (0.0, 1.0, -40.0, -39.0),  # far lower tail: Phi underflows in linear space
    (0.0, 1.0, 30.0, 1e4),  # far upper tail, half-infinite in effect
    (0.0, 1e-4, 0.5, 1.0),  # 5000 standard deviations out
]


@pytest.mark.parametrize("mean,std,low,high", CASES)
def test_matches_scipy_truncnorm(mean, std, low, high):
    rng = np.random.default_rng(42)
    n = 4000
    x = truncnorm_sample(rng, np.full(n, mean), np.full(n, std), low, high)
    assert np.all((x >= low) & (x <= high)) and np.all(np.isfinite(x))
    ref = stats.truncnorm((low - mean) / std, (high - mean) / std, loc=mean, scale=std)
    assert stats.kstest(x, ref.cdf).pvalue > 1e-3


def test_vectorised_mixed_elements_stay_in_the_unit_box():
    rng = np.random.default_rng(0)
    mean = rng.random(100_000)
    std = np.exp(rng.uniform(np.log(1e-4), np.log(2.0), mean.size))
    x = truncnorm_sample(rng, mean, std)
    assert x.shape == mean.shape and np.all((x >= 0.0) & (x <= 1.0))


def test_extreme_uniforms_give_the_interval_ends():
    u = np.array([0.0, np.nextafter(1.0, 0.0)])
    x = truncnorm_from_uniform(u, np.full(2, 0.5), np.full(2, 0.1))
    assert x[0] == 0.0 and x[1] == pytest.approx(1.0, abs=1e-10)  # 1-u = 1e-16 of the mass
    x = truncnorm_from_uniform(np.array([0.5]), np.array([0.0]), np.array([1.0]), 30.0, 1e4)
    assert 30.0 < x[0] < 30.1  # the median of a far-tail interval hugs its inner end


def test_consumes_one_uniform_per_element():
    a, b = np.random.default_rng(3), np.random.default_rng(3)
    truncnorm_sample(a, np.full(7, 0.5), np.full(7, 0.1))
    b.random(7)
    assert a.random() == b.random()
