"""Samplers by name: ``make_sampler`` builds one, ``load_sampler`` restores a checkpoint."""

from __future__ import annotations

from typing import Mapping

import numpy as np

from pipeline.errors import ConfigError, suggest
from pipeline.samplers import state as st
from pipeline.samplers.base import Sampler
from pipeline.samplers.cma_sampler import CMA_NAMES, CMASampler
from pipeline.samplers.config import SamplerConfig
from pipeline.samplers.kdsampler import MODES, KDTreeSampler
from pipeline.samplers.random_sampler import RandomSampler

SAMPLER_NAMES: tuple[str, ...] = (*MODES, *CMA_NAMES, "random")

DESCRIPTIONS: dict[str, str] = {
    "sequential": "kd-tree importance sampler carrying its samples (stale) into the next run",
    "independent": "kd-tree importance sampler started fresh for every run",
    "restart-best": "fresh kd-tree sampler that evaluates the previous run's best first",
    "cma": "CMA-ES (cma package) on the unit box, a cold start from the initial guess every run",
    "cma-warm": "CMA-ES whose chain carries mean, step size and covariance into the next run",
    "random": "uniform random search",
}


def check_sampler_name(name: str, *, field: str = "sampler") -> str:
    """``name`` if it is a known sampler, else a ConfigError listing the valid names."""
    if name not in SAMPLER_NAMES:
        raise ConfigError(
            f"unknown sampler {name!r}{suggest(str(name), SAMPLER_NAMES)}; "
            f"valid: {', '.join(SAMPLER_NAMES)}",
            field=field,
        )
    return name


def make_sampler(
    name: str,
    dim: int,
    *,
    seed: int | np.random.SeedSequence,
    config: SamplerConfig = SamplerConfig(),
) -> Sampler:
    """A new sampler ``name`` (one of ``SAMPLER_NAMES``) over [0,1]^dim.

    All its randomness comes from one PCG64 generator built from ``seed``. Call
    ``begin_run(initial_guess)`` before the first ``ask``.
    """
    check_sampler_name(name)
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
        raise ConfigError(f"must be an integer >= 1, got {dim!r}", field="dim")
    if not isinstance(config, SamplerConfig):
        raise ConfigError(f"must be a SamplerConfig, got {type(config).__name__}", field="config")
    rng = st.make_rng(seed)
    if name in MODES:
        return KDTreeSampler(name, int(dim), rng, config)
    if name in CMA_NAMES:
        return CMASampler(name, int(dim), rng, config)
    return RandomSampler(int(dim), rng, config)


def load_sampler(arrays: Mapping[str, np.ndarray]) -> Sampler:
    """The sampler saved by ``sampler.state_arrays()`` (e.g. read back with ``np.load``).

    The restored sampler continues exactly where the saved one was: same next asks.
    """
    arrays = dict(arrays)  # also accepts an NpzFile
    st.check_format(arrays)
    name = check_sampler_name(st.get_str(arrays, "name"), field="name")
    config = SamplerConfig.from_json(st.get_str(arrays, "config"))
    if name in MODES:
        return KDTreeSampler.from_arrays(arrays, config)
    if name in CMA_NAMES:
        return CMASampler.from_arrays(arrays, config)
    return RandomSampler.from_arrays(arrays, config)
