"""A sampler restored from another chain's last state, for a warm re-tuned run.

``warm_sampler(state, name=..., dim=..., config=...)`` is ``load_sampler`` plus the checks and
the settings a warm start needs (``pipeline.runner.warmstart``): the state must be of the same
sampler and dimension D, and the new run uses the new run's ``SamplerConfig`` (its
``n_random``, ``batch_size`` and ``[sampler]`` options), not the one saved with the state.
The caller then calls ``begin_run(initial_guess)`` as for the next step of a chain, which is
what carries the state over: ``sequential`` marks every sample stale, ``cma-warm`` starts from
the saved run's final mean, step size and covariance, ``restart-best`` re-evaluates its best.
The saved RNG state continues, so a warm run is as deterministic as a chain's later step.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from pipeline.errors import ConfigError
from pipeline.samplers import state as st
from pipeline.samplers.base import Sampler
from pipeline.samplers.config import SamplerConfig
from pipeline.samplers.kdsampler import MODES
from pipeline.samplers.registry import load_sampler


def warm_sampler(state: Mapping[str, np.ndarray], *, name: str, dim: int,
                 config: SamplerConfig) -> Sampler:
    """The sampler saved in ``state`` (``state_arrays()``), checked and set to ``config``.

    Raises ConfigError when the state is of another sampler than ``name`` or another
    dimension than ``dim``."""
    arrays = dict(state)
    saved, saved_dim = st.get_str(arrays, "name"), st.get_int(arrays, "dim")
    if saved != name:
        raise ConfigError(f"a warm start of a {name!r} run needs a {name!r} state, got a "
                          f"{saved!r} one", field="warm_from")
    if saved_dim != int(dim):
        raise ConfigError(f"a warm start needs a state of dimension D = {dim}, got "
                          f"D = {saved_dim}", field="warm_from")
    if name in MODES:
        # the tree is rebuilt from the samples: with the new config its selection exponent
        # is the new one too
        arrays["config"] = st.str_array(config.to_json())
        return load_sampler(arrays)
    # CMA-ES replays the saved run with the saved config (that regenerates its samples); the
    # new config takes over at the next begin_run (population, step sizes)
    sampler = load_sampler(arrays)
    sampler.config = config
    return sampler
