"""A cheap synthetic stand-in for ``TransitionProblem`` (tests and the runner's smoke checks).

It has the problem interface the runner uses (``dim``, ``initial_guess()``, ``evaluate(x)``,
``evaluate_batch(X)``) with a smooth landscape that depends on the spec's sigmas and goal offset,
so a sigma sweep changes it a little, like the real problem. Select it with
``problem_factory="pipeline.runner.synthetic:build_problem"``. A spec whose source or target clip
file is named ``fail*`` (e.g. ``fail.toml``) raises in ``build_problem`` (to test failed runs).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pipeline.errors import ClipError
from pipeline.motion.result import EvalResult
from pipeline.motion.spec import TransitionSpec


class SyntheticProblem:
    """Fitness exp(-|x - c|^2 / (2 w^2)) with the centre c and width w set by the spec."""

    def __init__(self, spec: TransitionSpec):
        self.spec = spec
        self.dim = 34 * spec.control_points
        phase = spec.root_offset[0] + math.radians(spec.heading)
        self._centre = 0.5 + 0.3 * np.sin(np.arange(self.dim) * 0.7 + phase)
        finite = [v for v in (spec.sigmas.P, spec.sigmas.J / 100.0) if math.isfinite(v)]
        self._width = 0.25 * (1.0 + sum(finite))

    def initial_guess(self) -> np.ndarray:
        return np.full(self.dim, 0.5)

    def evaluate(self, x: np.ndarray) -> EvalResult:
        d2 = float(np.sum((np.asarray(x) - self._centre) ** 2))
        f = math.exp(-d2 / (2.0 * self._width ** 2 * self.dim / 34.0))
        return EvalResult(fitness=f, f_E=f, mu_P=d2, mu_R=0.0, mu_V=0.0, mu_J=0.0, mu_D=0.0,
                          i_max=int(10 * f), t_max=0.1 * f)

    def evaluate_batch(self, X: np.ndarray) -> list[EvalResult]:
        return [self.evaluate(x) for x in np.asarray(X)]


def build_problem(spec: TransitionSpec) -> SyntheticProblem:
    if any(Path(c.clip.split("#")[0]).stem.startswith("fail") for c in (spec.source, spec.target)):
        raise ClipError("synthetic failure requested by clip name 'fail'", field="clip")
    return SyntheticProblem(spec)
