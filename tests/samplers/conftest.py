"""Small seeded problems shared by the sampler tests."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.samplers.landscapes import landscape_schedule


@pytest.fixture(scope="session")
def sweep():
    """Three steps of a 6-D synthetic sweep (the modes drift and sharpen)."""
    return landscape_schedule(6, 3, seed=1)


class Bowl:
    """A 4-D single-peak problem with fitness in (0, 1]; ``scale`` multiplies the fitness."""

    dim = 4

    def __init__(self, centre=0.3, scale=1.0):
        self.centre, self.scale = centre, scale

    def initial_guess(self) -> np.ndarray:
        return np.full(self.dim, 0.5)

    def evaluate_batch(self, X):
        X = np.asarray(X)
        return list(self.scale * np.exp(-np.sum((X - self.centre) ** 2, axis=1) / 0.05))


@pytest.fixture
def bowl():
    return Bowl()


@pytest.fixture
def make_bowl():
    """``Bowl`` itself, for tests that need several (test modules must not import conftest)."""
    return Bowl
