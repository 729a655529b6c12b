"""The spacetime problem: start/end states, trajectory parameters, simulation, goals, fitness.

Public entry points (kept small so the sampler, runner and exporters can build on them):

- ``TransitionSpec`` / ``Sigmas`` / ``Environment``: plain frozen data describing one transition;
- ``build_problem(spec)`` -> ``TransitionProblem`` with ``dim``, ``initial_guess()``,
  ``evaluate(x)``, ``evaluate_batch(X)``, ``with_sigmas(s)`` and ``trajectory(x)``;
- ``EvalResult``: the fitness of one vector and its goal parts.
"""

from pipeline.motion.result import EvalResult
from pipeline.motion.spec import Box, ClipState, Environment, MeshProp, Sigmas, TransitionSpec

__all__ = [
    "Box",
    "ClipState",
    "Environment",
    "EvalResult",
    "MeshProp",
    "Sigmas",
    "TransitionSpec",
    "build_problem",
]


def build_problem(spec, **kwargs):
    """Build (or fetch from this process's cache) the problem for ``spec``."""
    from pipeline.motion.problem import build_problem as _build

    return _build(spec, **kwargs)
