"""Estimate the CPU cost of a manifest from a short timing of one transition's evaluations."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pipeline.jobs import Chain
from pipeline.runner.worker import DEFAULT_FACTORY, problem_for


@dataclass(frozen=True)
class Calibration:
    """``evaluations`` random samples of ``transition`` took ``seconds`` of CPU (build excluded);
    ``build_s``: time to build the problem once."""

    transition: str
    evaluations: int
    seconds: float
    build_s: float

    @property
    def per_evaluation_s(self) -> float:
        return self.seconds / max(self.evaluations, 1)


def calibrate(chains: list[Chain], *, seconds: float = 1.0, batch: int = 8,
              factory: str = DEFAULT_FACTORY, seed: int = 0) -> Calibration:
    """Evaluate seeded uniform-random batches of the first run's problem for about ``seconds``."""
    job = chains[0].runs[0]
    t0 = time.perf_counter()
    problem = problem_for(job.spec, factory)
    build_s = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    n, c0 = 0, time.process_time()
    problem.evaluate_batch(problem.initial_guess()[None, :])
    n += 1
    while time.process_time() - c0 < seconds:
        problem.evaluate_batch(rng.random((batch, problem.dim)))
        n += batch
    return Calibration(job.transition, n, time.process_time() - c0, build_s)
