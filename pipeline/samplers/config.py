"""``SamplerConfig``: every tunable of every sampler, frozen and validated
(docs/design.md#samplers).

One config type serves all samplers so a manifest can carry one ``[sampler]`` table and a
checkpoint can store it as one JSON string. Fields a sampler does not use are ignored by it.

Chosen values (documented in ``docs/samplers.md``):

- ``rel_std = 0.5``: a mutation's standard deviation in dimension i is half the chosen leaf's
  width in i, so about 68% of a mutation of a sample in the middle of its leaf stays inside the
  leaf (refining it) while the tails reach the neighbouring leaves. On the 10-D benchmark sweep
  (5 seeds, 4,000 evaluations per step) 0.25, 0.5 and 1.0 differed by less than the spread over
  seeds at every checkpoint; in 170-D leaf mutations hardly ever beat the greedy branch, so the
  value barely matters there. 0.5 is the middle of that range.
- ``batch_size = 32``: the number of consecutive samples asked from one frozen tree (see
  ``docs/samplers.md``, "Batches"). It is part of the sampler's definition: a run's samples
  depend on it, but not on how a driver chunks or orders the evaluation of a batch.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from pipeline.errors import ConfigError, suggest


@dataclass(frozen=True)
class SamplerConfig:
    """Tunables of the samplers. Units are fractions of the unit box unless said otherwise.

    n_random: uniform random samples after the initial guess in every run (thesis: 250).
    p_greedy: probability of mutating the current best instead of a chosen leaf.
    greedy_sigma: standard deviation of the greedy mutation, per dimension.
    rel_std: mutation standard deviation as a fraction of the chosen leaf's width.
    sigma_min, sigma_max: the mutation standard deviation is clipped to this range.
    exponent: e in the selection weight w * V**e (1: importance sampling; 0: fitness-proportional).
    n_keep: in sequential mode, prune the carried sample set to this many samples (None: keep all).
    batch_size: samples asked from one frozen tree before the tree takes in their fitness.
    cma_sigma0: CMA-ES initial step size on the unit box (chosen by ``bench optimizer``).
    cma_warm_sigma0: step size of a ``cma-warm`` run after the first (None: the step size the
        previous run ended with).
    cma_popsize: CMA-ES population size (None: the cma package default, 4 + 3 ln D).
    cma_stall_generations: restart CMA-ES when its best has not improved for this many
        generations (0: only on cma's own termination tests).
    cma_popsize_growth: population factor of each restart (IPOP: 2; 1: same population).
    """

    n_random: int = 250
    p_greedy: float = 0.2
    greedy_sigma: float = 0.01
    rel_std: float = 0.5
    sigma_min: float = 1e-4
    sigma_max: float = 1.0
    exponent: int = 1
    n_keep: int | None = None
    batch_size: int = 32
    cma_sigma0: float = 0.03
    cma_warm_sigma0: float | None = None
    cma_popsize: int | None = None
    cma_stall_generations: int = 60
    cma_popsize_growth: float = 2.0

    def __post_init__(self) -> None:
        _check_int(self, "n_random", minimum=0)
        _check_float(self, "p_greedy", 0.0, 1.0, closed_low=True)
        _check_float(self, "greedy_sigma", 0.0, math.inf)
        _check_float(self, "rel_std", 0.0, math.inf)
        _check_float(self, "sigma_min", 0.0, math.inf)
        _check_float(self, "sigma_max", 0.0, math.inf)
        if self.sigma_min > self.sigma_max:
            raise ConfigError(
                f"must be <= sigma_max ({self.sigma_max}), got {self.sigma_min}", field="sigma_min"
            )
        if self.exponent not in (0, 1) or isinstance(self.exponent, bool):
            raise ConfigError(f"must be 0 or 1, got {self.exponent!r}", field="exponent")
        if self.n_keep is not None:
            _check_int(self, "n_keep", minimum=1)
        _check_int(self, "batch_size", minimum=1)
        _check_float(self, "cma_sigma0", 0.0, math.inf)
        if self.cma_warm_sigma0 is not None:
            _check_float(self, "cma_warm_sigma0", 0.0, math.inf)
        if self.cma_popsize is not None:
            _check_int(self, "cma_popsize", minimum=2)
        _check_int(self, "cma_stall_generations", minimum=0)
        _check_float(self, "cma_popsize_growth", 1.0, 16.0, closed_low=True)

    def to_json(self) -> str:
        """The config as one JSON object (for checkpoints and run records)."""
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_dict(cls, values: dict[str, Any], *, source: str | None = None) -> "SamplerConfig":
        """Build from a mapping (a manifest table or a checkpoint); unknown keys are errors."""
        valid = [f.name for f in fields(cls)]
        for key in values:
            if key not in valid:
                raise ConfigError(
                    f"unknown sampler setting {key!r}{suggest(key, valid)}; "
                    f"valid: {', '.join(valid)}",
                    field=key,
                    source=source,
                )
        return cls(**values)

    @classmethod
    def from_json(cls, text: str) -> "SamplerConfig":
        return cls.from_dict(json.loads(text))


def _check_int(cfg: SamplerConfig, name: str, *, minimum: int) -> None:
    value = getattr(cfg, name)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"must be an integer, got {value!r}", field=name)
    if value < minimum:
        raise ConfigError(f"must be >= {minimum}, got {value}", field=name)


def _check_float(
    cfg: SamplerConfig, name: str, low: float, high: float, *, closed_low: bool = False
) -> None:
    """Require a finite real in (low, high] (or [low, high] with ``closed_low``)."""
    value = getattr(cfg, name)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"must be a finite number, got {value!r}", field=name)
    too_low = value < low if closed_low else value <= low
    if too_low or value > high:
        bracket = "[" if closed_low else "("
        raise ConfigError(f"must be in {bracket}{low}, {high}], got {value}", field=name)
