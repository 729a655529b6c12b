"""Synthetic fitness landscapes that mimic a sigma sweep, for tests and the sampler benchmark.

A landscape is a (max-)mixture of Gaussian bumps on [0,1]^D shaped like the physics fitness
(eq. 8.6/8.14, an exp of minus a weighted mean squared error):

    f(x) = max_k a_k exp(-mu_k(x) / (2 (sigma r_k)^2)),   mu_k(x) = mean_i c_i (x_i - m_k,i)^2

The max (rather than a sum) keeps f in [0, 1] like the physics fitness, and keeps every mode a
separate optimum even where broad modes overlap.

- mode 0 is the global one (a = 1) and narrow (r = 0.6); the others are lower (a in [0.4, 0.8])
  and broader (r in [1, 1.6]), so a sampler can settle on a local mode;
- c_i (mean 1, log-uniform over a 25x range) makes some dimensions matter more than others,
  like trajectory parameters do;
- the initial guess lies near a local mode (mode 1), like a decent but improvable hand guess.

``landscape_schedule`` returns one landscape per step of a sweep: step by step sigma shrinks
geometrically (the goal sharpens: fitness values drop, the modes narrow) and every mode centre
drifts by N(0, drift^2) per dimension, so the previous step's samples are informative but not
exact. A landscape has the problem interface ``optimize`` needs: ``dim``, ``initial_guess()``
and ``evaluate_batch(X)`` (returning a float64 array).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class MixtureLandscape:
    """One step of a synthetic sweep. Arrays: centers (K, D), amplitudes (K,), widths (K,),
    dim_weights (D,), guess (D,); sigma is the sharpness (in box units)."""

    name: str
    step: int
    sigma: float
    centers: np.ndarray
    amplitudes: np.ndarray
    widths: np.ndarray
    dim_weights: np.ndarray
    guess: np.ndarray

    @property
    def dim(self) -> int:
        return self.centers.shape[1]

    def initial_guess(self) -> np.ndarray:
        """(D,) copy of the starting point (near a local mode)."""
        return self.guess.copy()

    def evaluate_batch(self, X: np.ndarray) -> np.ndarray:
        """(n,) fitness of the rows of X (n, D)."""
        X = np.asarray(X, dtype=np.float64).reshape(-1, self.dim)
        diff = X[:, None, :] - self.centers[None, :, :]  # (n, K, D)
        mu = np.einsum("nkd,nkd,d->nk", diff, diff, self.dim_weights) / self.dim
        scale = 2.0 * (self.sigma * self.widths) ** 2  # (K,)
        return np.max(np.exp(-mu / scale) * self.amplitudes, axis=1)

    def evaluate(self, x: np.ndarray) -> float:
        return float(self.evaluate_batch(np.asarray(x)[None, :])[0])


def landscape_schedule(
    dim: int,
    n_steps: int = 5,
    *,
    seed: int = 0,
    n_modes: int = 5,
    sigma_start: float = 0.12,
    sigma_end: float = 0.05,
    drift: float = 0.03,
    guess_noise: float = 0.2,
) -> list[MixtureLandscape]:
    """The sweep's landscapes, step 0 first. Deterministic in ``seed``."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, dim]))
    centers = rng.uniform(0.2, 0.8, size=(n_modes, dim))
    amplitudes = np.concatenate([[1.0], rng.uniform(0.3, 0.7, n_modes - 1)])
    widths = np.concatenate([[0.9], rng.uniform(1.0, 1.4, n_modes - 1)])
    weights = np.exp(rng.uniform(np.log(0.2), np.log(5.0), dim))
    weights /= weights.mean()
    guess = np.clip(centers[min(1, n_modes - 1)] + rng.normal(0.0, guess_noise, dim), 0.0, 1.0)
    sigmas = np.geomspace(sigma_start, sigma_end, n_steps) if n_steps > 1 else [sigma_start]
    steps = []
    for step, sigma in enumerate(sigmas):
        if step > 0:
            centers = np.clip(centers + rng.normal(0.0, drift, centers.shape), 0.05, 0.95)
        steps.append(
            MixtureLandscape(
                name=f"mixture-{dim}d",
                step=step,
                sigma=float(sigma),
                centers=centers.copy(),
                amplitudes=amplitudes,
                widths=widths,
                dim_weights=weights,
                guess=guess,
            )
        )
    return steps
