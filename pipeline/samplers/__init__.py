"""Samplers for the spacetime problem (docs/design.md#samplers): the sequential mutated kd-tree
importance sampler and its peers behind one ask/tell interface, a driver, and plain-array
checkpoints.

Typical use (one chain of runs over a schedule of goal values)::

    sampler = make_sampler("sequential", problem.dim, seed=seed_sequence)
    for problem in problems:                       # e.g. one per sigma value
        sampler.begin_run(problem.initial_guess())
        result = optimize(problem, sampler, budget=4000, batch_size=32)
        np.savez(path, **sampler.state_arrays())   # checkpoint; load_sampler(np.load(path))

See ``docs/samplers.md`` for the method, the batch semantics and the benchmark numbers.
"""

from pipeline.samplers.base import KINDS, Sampler
from pipeline.samplers.config import SamplerConfig
from pipeline.samplers.driver import OptimizeResult, optimize
from pipeline.samplers.registry import (
    DESCRIPTIONS,
    SAMPLER_NAMES,
    check_sampler_name,
    load_sampler,
    make_sampler,
)

__all__ = [
    "DESCRIPTIONS",
    "KINDS",
    "OptimizeResult",
    "SAMPLER_NAMES",
    "Sampler",
    "SamplerConfig",
    "check_sampler_name",
    "load_sampler",
    "make_sampler",
    "optimize",
]
