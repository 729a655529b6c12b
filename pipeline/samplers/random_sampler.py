"""``random``: the initial guess, then uniform random samples in the box (the floor to beat)."""

from __future__ import annotations

import numpy as np

from pipeline.samplers import state as st
from pipeline.samplers.base import Sampler
from pipeline.samplers.config import SamplerConfig

# Uniform samples never wait for fitness, so a block is as long as anyone could ask for.
_UNBOUNDED = 1 << 62


class RandomSampler(Sampler):
    """Uniform random search; every run is independent of the previous ones."""

    def __init__(self, dim: int, rng: np.random.Generator, config: SamplerConfig):
        super().__init__("random", dim, rng, config)
        self._initial: np.ndarray | None = None

    def _begin_run(self, x0: np.ndarray) -> None:
        self._initial = x0

    def _next_block_length(self) -> int:
        return _UNBOUNDED

    def _start_block(self) -> int:
        return _UNBOUNDED

    def _ask_one(self) -> tuple[np.ndarray, str]:
        if self._initial is not None:
            x, self._initial = self._initial, None
            return x.copy(), "initial"
        return self._rng.random(self.dim), "random"

    def _tell(self, X: np.ndarray, f: np.ndarray, kinds: list[str]) -> None:
        pass  # nothing to learn

    def state_arrays(self) -> dict[str, np.ndarray]:
        arrays = self._base_state()
        arrays["initial"] = st.vector_or_empty(self._initial)
        return arrays

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], config: SamplerConfig) -> "RandomSampler":
        self = cls(st.get_int(arrays, "dim"), np.random.default_rng(0), config)
        self._load_base(arrays)
        self._initial = st.vector_or_none(st.require(arrays, "initial"))
        return self
