"""``cma``: CMA-ES (the ``cma`` package) on the unit box behind the ask/tell interface.

- Bounds [0, 1] through cma's default boundary transform, so every asked sample is in the box.
- Its normal deviates come from this sampler's own ``numpy.random.Generator`` (cma's ``randn``
  option) and its ``seed`` option is NaN, so cma never seeds or draws from numpy's global RNG.
- cma minimises; it is told ``-log(max(f, 1e-300))``. CMA-ES uses only the ranks of the values
  for its updates, so this changes nothing but its termination tests, which would otherwise
  fire on the tiny fitness ranges of exp(-error) landscapes. If cma still stops (e.g. all
  fitness 0 for many generations), it restarts from its favourite point with the run's sigma0.
- A run starts with the initial guess (kind ``initial``; not told to cma), then populations
  (kind ``mutation``). The first run of a chain centres cma on the initial guess; later runs
  warm-start from the previous run's ``result.xfavorite`` with ``cma_warm_sigma0``.
- Blocks: the first block of a run is the initial guess plus one population, later blocks one
  population each. A partly told population at the end of a run is dropped.

Checkpoints hold the run's start (centre, sigma, RNG state) and every told sample and fitness;
loading replays the run's populations through a fresh cma object, which regenerates the same
samples (the RNG state after the replay is checked against the saved one).
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.samplers import state as st
from pipeline.samplers.base import Sampler
from pipeline.samplers.config import SamplerConfig

_TINY = 1e-300


class CMASampler(Sampler):
    """CMA-ES with its own RNG, warm-started across the runs of a chain."""

    def __init__(self, dim: int, rng: np.random.Generator, config: SamplerConfig):
        super().__init__("cma", dim, rng, config)
        self._es = None
        self._warm_x: np.ndarray | None = None  # previous run's xfavorite
        self._run_start = (np.zeros(0), 0.0, st.rng_to_array(rng))  # (centre, sigma0, rng)
        self._initial: np.ndarray | None = None
        self._run_x0 = np.zeros(0)
        self._pop: np.ndarray | None = None  # (popsize, D) current population
        self._pop_pos = 0  # members handed out
        self._pop_told: list[float] = []
        self._log_X: list[np.ndarray] = []  # every told sample of the run (replay log)
        self._log_f: list[float] = []
        self._restarts = 0

    @property
    def popsize(self) -> int:
        if self.config.cma_popsize is not None:
            return self.config.cma_popsize
        return 4 + int(3 * math.log(self.dim))  # cma's default

    @property
    def xfavorite(self) -> np.ndarray | None:
        """(D,) cma's current favourite point (its mean, clipped to the box); None before a run."""
        if self._es is None:
            return None
        return np.clip(np.asarray(self._es.result.xfavorite, dtype=np.float64), 0.0, 1.0)

    # ----------------------------------------------------------------------------- run control
    def _end_run(self) -> None:
        if self._es is not None:
            self._warm_x = self.xfavorite

    def _begin_run(self, x0: np.ndarray) -> None:
        cfg = self.config
        if self._warm_x is None:
            centre, sigma0 = x0, cfg.cma_sigma0
        else:
            warm = cfg.cma_warm_sigma0
            centre, sigma0 = self._warm_x, cfg.cma_sigma0 if warm is None else warm
        self._setup_run(x0, centre, float(sigma0))

    def _setup_run(self, x0: np.ndarray, centre: np.ndarray, sigma0: float) -> None:
        self._run_x0 = x0.copy()
        self._run_start = (centre.copy(), sigma0, st.rng_to_array(self._rng))
        self._es = self._new_es(centre, sigma0)
        self._initial = x0
        self._pop, self._pop_pos, self._pop_told = None, 0, []
        self._log_X, self._log_f = [], []
        self._restarts = 0

    def _new_es(self, centre: np.ndarray, sigma0: float):
        import cma  # imported here: only this sampler needs it

        opts = {
            "bounds": [0.0, 1.0],
            "randn": self._randn,
            "seed": float("nan"),  # NaN: cma neither seeds nor reads numpy's global RNG
            "popsize": self.popsize,
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
        }
        return cma.CMAEvolutionStrategy(centre, sigma0, opts)

    def _randn(self, *shape: int) -> np.ndarray:
        return self._rng.standard_normal(shape)

    # ----------------------------------------------------------------------------- blocks
    def _next_block_length(self) -> int:
        return self.popsize + (1 if self._asked == 0 else 0)

    def _start_block(self) -> int:
        length = self._next_block_length()
        self._pop = np.clip(np.asarray(self._es.ask(), dtype=np.float64), 0.0, 1.0)
        self._pop_pos, self._pop_told = 0, []
        return length

    def _ask_one(self) -> tuple[np.ndarray, str]:
        if self._initial is not None:
            x, self._initial = self._initial, None
            return x.copy(), "initial"
        self._pop_pos += 1
        return self._pop[self._pop_pos - 1].copy(), "mutation"

    def _tell(self, X: np.ndarray, f: np.ndarray, kinds: list[str]) -> None:
        for x, fi, kind in zip(X, f.tolist(), kinds):
            self._log_X.append(x.copy())
            self._log_f.append(fi)
            if kind == "mutation":
                self._pop_told.append(fi)
        if self._pop is not None and len(self._pop_told) == len(self._pop):
            self._tell_population()

    def _tell_population(self) -> None:
        values = [-math.log(max(fi, _TINY)) for fi in self._pop_told]
        self._es.tell(list(self._pop), values)
        self._pop, self._pop_pos, self._pop_told = None, 0, []
        if self._es.stop():
            self._es = self._new_es(self.xfavorite, self._run_start[1])
            self._restarts += 1

    # ----------------------------------------------------------------------------- checkpoints
    def state_arrays(self) -> dict[str, np.ndarray]:
        arrays = self._base_state()
        centre, sigma0, rng0 = self._run_start
        arrays.update(
            warm_x=st.vector_or_empty(self._warm_x),
            run_x0=self._run_x0.copy(),
            run_centre=centre.copy(),
            run_sigma0=np.array(sigma0),
            run_rng=rng0.copy(),
            told_X=np.asarray(self._log_X, dtype=np.float64).reshape(-1, self.dim),
            told_f=np.asarray(self._log_f, dtype=np.float64),
        )
        return arrays

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], config: SamplerConfig) -> "CMASampler":
        """Rebuild by replaying the current run through a fresh cma object."""
        dim = st.get_int(arrays, "dim")
        self = cls(dim, np.random.default_rng(0), config)
        self._warm_x = st.vector_or_none(st.require(arrays, "warm_x"))
        self._run = int(st.require(arrays, "counters")[0])
        if self._run >= 0:
            self._replay(arrays)
        self._load_base(arrays)
        return self

    def _replay(self, arrays: dict[str, np.ndarray]) -> None:
        """Redo the run's asks and tells one by one; they regenerate the saved samples."""
        self._rng = st.rng_from_array(st.require(arrays, "run_rng"))
        centre = np.asarray(st.require(arrays, "run_centre"), dtype=np.float64)
        self._setup_run(np.asarray(st.require(arrays, "run_x0"), dtype=np.float64), centre,
                        st.get_float(arrays, "run_sigma0"))
        told_X = st.require(arrays, "told_X").reshape(-1, self.dim)
        out_X = st.require(arrays, "outstanding_X").reshape(-1, self.dim)
        for x, f in zip(told_X, st.require(arrays, "told_f")):
            self._replay_ask(x)
            self.tell(x[None, :], np.array([f]))
        for x in out_X:
            self._replay_ask(x)
        if not np.array_equal(st.rng_to_array(self._rng), st.require(arrays, "rng")):
            raise ValueError("cma checkpoint: replay did not reproduce the saved RNG state")

    def _replay_ask(self, expected: np.ndarray) -> None:
        x, _ = self.ask(1)
        if not np.array_equal(x[0], expected):
            raise ValueError("cma checkpoint: replay did not reproduce the saved samples")
