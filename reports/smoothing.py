"""The thesis's triangular smoothing of fitness curves (eq. 10.1).

    f_s(s) = sum_{d=-a}^{a} (1 - |d|/a) f_b(s + d)                       (10.1)

with a = 300 samples in the thesis. The weights here are normalized so they sum to 1 (the
thesis's plain sum is ``a`` times the average). At the ends of a curve the window runs past the
first or last sample; those terms are dropped and the remaining weights renormalized to sum to 1
(no padding), so a constant curve stays exactly constant and the first and last values are
averages of the samples that exist. Because the kernel is linear, smoothing the mean over repeats
equals the mean of the smoothed repeats.
"""

from __future__ import annotations

import numpy as np

THESIS_WIDTH = 300  # a, samples


def triangular_weights(a: int = THESIS_WIDTH) -> np.ndarray:
    """The normalized weights w_d = (1 - |d|/a) / a for d = -a..a, shape (2a + 1,), sum 1.

    ``a = 1`` (or 0) is the identity: the only non-zero weight is w_0 = 1.
    """
    a = int(a)
    if a < 0:
        raise ValueError(f"smoothing width a must be >= 0 samples, got {a}")
    if a <= 1:
        return np.array([0.0, 1.0, 0.0]) if a == 1 else np.array([1.0])
    d = np.arange(-a, a + 1)
    w = 1.0 - np.abs(d) / a
    return w / w.sum()


def smooth(y: np.ndarray, a: int = THESIS_WIDTH) -> np.ndarray:
    """``y`` (n,) smoothed by eq. 10.1 with edge renormalization; same shape, float64.

    NaNs are not allowed (a curve with NaNs should be cleaned first).
    """
    y = np.asarray(y, dtype=float)
    if y.ndim != 1:
        raise ValueError(f"expected a 1-D curve, got shape {y.shape}")
    n = len(y)
    if n == 0:
        return y.copy()
    w = triangular_weights(a)
    half = len(w) // 2
    total = np.convolve(y, w)[half:half + n]
    norm = np.convolve(np.ones(n), w)[half:half + n]
    return total / norm


def smooth_rows(Y: np.ndarray, a: int = THESIS_WIDTH) -> np.ndarray:
    """Every row of ``Y`` (k, n) smoothed with :func:`smooth`."""
    Y = np.atleast_2d(np.asarray(Y, dtype=float))
    return np.stack([smooth(row, a) for row in Y]) if len(Y) else Y.copy()
