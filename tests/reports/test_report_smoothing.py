"""The triangular smoothing kernel of thesis eq. 10.1."""

from __future__ import annotations

import numpy as np
import pytest

from reports.smoothing import THESIS_WIDTH, smooth, smooth_rows, triangular_weights


@pytest.mark.parametrize("a", [1, 2, 7, 300])
def test_weights_sum_to_one_and_follow_eq_10_1(a):
    w = triangular_weights(a)
    assert len(w) == 2 * a + 1
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    d = np.arange(-a, a + 1)
    expected = 1 - np.abs(d) / a
    np.testing.assert_allclose(w, expected / expected.sum())
    assert w[0] == w[-1] == 0.0  # |d| = a carries no weight
    np.testing.assert_allclose(w, w[::-1])


def test_thesis_width_is_300():
    assert THESIS_WIDTH == 300


@pytest.mark.parametrize("n", [1, 5, 40, 299, 601, 2000])
def test_constant_curve_stays_constant(n):
    y = np.full(n, 0.37)
    np.testing.assert_allclose(smooth(y, 300), y, rtol=0, atol=1e-15)


def test_interior_is_the_normalized_sum_of_eq_10_1():
    rng = np.random.default_rng(0)
    y = np.cumsum(rng.random(1000))  # a rising best-so-far-like curve
    a, s = 50, 500
    w = 1 - np.abs(np.arange(-a, a + 1)) / a
    expected = np.sum(w * y[s - a:s + a + 1]) / w.sum()
    assert smooth(y, a)[s] == pytest.approx(expected, rel=1e-12)


def test_edges_renormalize_over_the_samples_that_exist():
    y = np.arange(10, dtype=float)
    a = 4
    w = 1 - np.abs(np.arange(-a, a + 1)) / a
    # s = 0: only d >= 0 exists
    expected0 = np.sum(w[a:] * y[:a + 1]) / w[a:].sum()
    assert smooth(y, a)[0] == pytest.approx(expected0)
    expected9 = np.sum(w[:a + 1] * y[9 - a:]) / w[:a + 1].sum()
    assert smooth(y, a)[9] == pytest.approx(expected9)


def test_linear_curve_is_unchanged_in_the_interior():
    y = np.linspace(0, 1, 200)
    out = smooth(y, 20)
    np.testing.assert_allclose(out[20:-20], y[20:-20], atol=1e-12)


def test_width_one_is_the_identity_and_rows_match():
    y = np.random.default_rng(1).random(30)
    np.testing.assert_allclose(smooth(y, 1), y)
    rows = np.stack([y, 2 * y])
    np.testing.assert_allclose(smooth_rows(rows, 5), np.stack([smooth(y, 5), 2 * smooth(y, 5)]))


def test_bad_input():
    with pytest.raises(ValueError):
        triangular_weights(-1)
    with pytest.raises(ValueError):
        smooth(np.zeros((2, 2)))
    assert smooth(np.array([])).shape == (0,)
