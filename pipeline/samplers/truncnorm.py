"""Exact truncated normal sampling by the inverse CDF, safe far out in the tails.

A mutation (docs/design.md#kd-tree-sampler) draws each coordinate from N(mean, std^2) restricted to
[low, high]. Rejection sampling would loop for ever when the box edge is many standard
deviations from the mean (std is as small as 1e-4 here), and a lookup table is not exact, so
this inverts the CDF in log space:

    z = Phi^-1( (1-u) Phi(a) + u Phi(b) ),   a = (low-mean)/std, b = (high-mean)/std

evaluated as ``ndtri_exp(logaddexp(log1p(-u) + log Phi(a), log u + log Phi(b)))``. When the
interval lies in the upper tail (a > 0) Phi(a) and Phi(b) are both close to 1 and their
difference cancels, so that case is mirrored onto the lower tail (z -> -z, [a, b] -> [-b, -a]),
where ``log_ndtr`` keeps full relative precision down to a = -1e4 and beyond.
"""

from __future__ import annotations

import numpy as np
from scipy.special import log_ndtr, ndtri_exp


def truncnorm_from_uniform(
    u: np.ndarray, mean: np.ndarray, std: np.ndarray, low: float | np.ndarray = 0.0,
    high: float | np.ndarray = 1.0,
) -> np.ndarray:
    """Map uniforms u in [0, 1) to N(mean, std^2) truncated to [low, high], elementwise.

    All arguments broadcast to one shape (e.g. (D,)); std > 0 and low < high are required.
    The result is clipped to [low, high] so rounding can never leave the box.
    """
    mean = np.asarray(mean, dtype=np.float64)
    std = np.asarray(std, dtype=np.float64)
    a = (low - mean) / std
    b = (high - mean) / std
    flip = a > 0.0
    # Mirror upper-tail intervals onto the lower tail, where log Phi is accurate.
    lo = np.where(flip, -b, a)
    hi = np.where(flip, -a, b)
    with np.errstate(divide="ignore"):  # u == 0 gives log(0) = -inf, which logaddexp handles
        log_p = np.logaddexp(np.log1p(-u) + log_ndtr(lo), np.log(u) + log_ndtr(hi))
    # np.clip costs several times more than minimum/maximum on small arrays
    z = np.minimum(np.maximum(ndtri_exp(log_p), lo), hi)
    z = np.where(flip, -z, z)
    return np.minimum(np.maximum(mean + std * z, low), high)


def truncnorm_sample(
    rng: np.random.Generator, mean: np.ndarray, std: np.ndarray,
    low: float | np.ndarray = 0.0, high: float | np.ndarray = 1.0,
) -> np.ndarray:
    """One draw per element of N(mean, std^2) truncated to [low, high] (default the unit box).

    Consumes exactly ``mean.size`` uniforms from ``rng`` (so a sampler's stream stays aligned).
    """
    mean = np.asarray(mean, dtype=np.float64)
    u = rng.random(mean.shape)
    return truncnorm_from_uniform(u, mean, std, low, high)
