"""The ask/tell protocol every sampler follows, and the bookkeeping they share.

Life cycle: ``begin_run(x0)`` starts a run (the first call a fresh one; later calls the next run
of a chain), then any number of ``ask(n)`` / ``tell(X, f)`` rounds. All vectors live in the
unit box [0,1]^D; fitness is >= 0, larger is better.

Blocks. A sampler hands out samples in *blocks*: consecutive samples that depend only on the
fitness of earlier blocks (the kd-tree sampler's batch of ``config.batch_size`` samples asked
from a frozen tree; a CMA-ES population). ``max_ask()`` says how many samples can be asked now:
the rest of the current block, or, once every asked sample has been told, the next block. A
run's sample sequence therefore depends on the config but never on how a caller splits a block
into ``ask`` calls or in what order a batch's evaluations finish.

``tell`` must report samples in the order they were asked (the rows are checked).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from pipeline.samplers import state as st
from pipeline.samplers.config import SamplerConfig

KINDS = ("initial", "random", "greedy", "mutation", "reeval")


class Sampler(ABC):
    """Base class: run counters, the queue of asked-but-untold samples, the current best."""

    def __init__(self, name: str, dim: int, rng: np.random.Generator, config: SamplerConfig):
        self.name = name
        self.dim = int(dim)
        self.config = config
        self._rng = rng
        self._run = -1  # index of the current run in the chain; -1 before the first begin_run
        self._asked = 0  # samples asked in the current run
        self._told = 0  # samples told in the current run
        self._block_end = 0  # run-local index where the current block ends
        self._out_X: list[np.ndarray] = []  # asked, not yet told (FIFO)
        self._out_kinds: list[str] = []
        self._best_x: np.ndarray | None = None
        self._best_f = -math.inf

    # ----------------------------------------------------------------------------- public API
    @property
    def run_index(self) -> int:
        """0 for the first run of a chain, 1 for the next, ...; -1 before ``begin_run``."""
        return self._run

    @property
    def n_evaluated(self) -> int:
        """Samples told in the current run."""
        return self._told

    @property
    def best_x(self) -> np.ndarray | None:
        """(D,) copy of the fittest sample evaluated in the current run (None before any)."""
        return None if self._best_x is None else self._best_x.copy()

    @property
    def best_fitness(self) -> float:
        """Fitness of ``best_x``; -inf before any evaluation in the current run."""
        return self._best_f

    def begin_run(self, initial_guess: np.ndarray) -> None:
        """Start the next run of the chain; its first ask returns ``initial_guess`` ((D,))."""
        x0 = self._check_vector(initial_guess, "initial_guess")
        self._end_run()
        self._run += 1
        self._asked = self._told = self._block_end = 0
        self._out_X, self._out_kinds = [], []
        self._best_x, self._best_f = None, -math.inf
        self._begin_run(x0)

    def max_ask(self) -> int:
        """How many samples ``ask`` may return now (0 while a finished block awaits its tells)."""
        if self._run < 0:
            return 0
        if self._asked < self._block_end:
            return self._block_end - self._asked
        if self._told < self._asked:
            return 0
        return self._next_block_length()

    def ask(self, n: int) -> tuple[np.ndarray, list[str]]:
        """(X, kinds): n samples (n, D) float64 in [0, 1] and their kinds (one of ``KINDS``)."""
        if self._run < 0:
            raise RuntimeError("call begin_run(initial_guess) before ask()")
        limit = self.max_ask()
        if not 0 <= n <= limit:
            raise ValueError(
                f"ask({n}): {limit} sample(s) can be asked now; tell the outstanding "
                f"{len(self._out_X)} first (see max_ask())"
            )
        X = np.empty((n, self.dim), dtype=np.float64)
        kinds: list[str] = []
        for i in range(n):
            if self._asked == self._block_end:
                self._block_end += self._start_block()
            X[i], kind = self._ask_one()
            kinds.append(kind)
            self._asked += 1
        self._out_X.extend(X.copy())
        self._out_kinds.extend(kinds)
        return X, kinds

    def tell(self, X: np.ndarray, fitness: np.ndarray) -> None:
        """Report the fitness (n,) >= 0 of the next n outstanding samples X (n, D), in ask order."""
        X = np.asarray(X, dtype=np.float64)
        f = np.asarray(fitness, dtype=np.float64).reshape(-1)
        n = len(f)
        if X.shape != (n, self.dim) or n > len(self._out_X):
            raise ValueError(
                f"tell: got X {X.shape} and {n} fitness values; {len(self._out_X)} outstanding "
                f"samples of dimension {self.dim}"
            )
        if not np.array_equal(X, np.asarray(self._out_X[:n]).reshape(n, self.dim)):
            raise ValueError("tell: X is not the next outstanding samples in ask order")
        if not (np.all(np.isfinite(f)) and np.all(f >= 0.0)):
            raise ValueError("tell: fitness must be finite and >= 0")
        kinds = self._out_kinds[:n]
        del self._out_X[:n], self._out_kinds[:n]
        for i in range(n):
            if f[i] > self._best_f:  # strict: the earliest of equal maxima stays the best
                self._best_f, self._best_x = float(f[i]), X[i].copy()
        self._told += n
        self._tell(X, f, kinds)

    def outstanding(self) -> tuple[np.ndarray, list[str]]:
        """(X (m, D), kinds): samples asked but not yet told (e.g. in a mid-batch checkpoint)."""
        X = np.asarray(self._out_X, dtype=np.float64).reshape(len(self._out_X), self.dim)
        return X, list(self._out_kinds)

    @abstractmethod
    def state_arrays(self) -> dict[str, np.ndarray]:
        """The full state as plain arrays (``np.savez``-able, no pickle); see ``load_sampler``."""

    # ----------------------------------------------------------------------------- subclass hooks
    def _end_run(self) -> None:
        """Called by ``begin_run`` while the previous run's best is still readable."""

    @abstractmethod
    def _begin_run(self, x0: np.ndarray) -> None:
        """Reset for a new run whose first sample is x0."""

    @abstractmethod
    def _next_block_length(self) -> int:
        """Length of the block that would start now (no side effects)."""

    @abstractmethod
    def _start_block(self) -> int:
        """Start the next block (take in the last block's fitness); returns its length."""

    @abstractmethod
    def _ask_one(self) -> tuple[np.ndarray, str]:
        """The next sample of the current block and its kind."""

    @abstractmethod
    def _tell(self, X: np.ndarray, f: np.ndarray, kinds: list[str]) -> None:
        """Take in told samples (already checked and counted)."""

    # ----------------------------------------------------------------------------- helpers
    def _check_vector(self, x: np.ndarray, what: str) -> np.ndarray:
        x = np.array(x, dtype=np.float64).reshape(-1)
        if x.shape != (self.dim,) or not np.all((x >= 0.0) & (x <= 1.0)):
            raise ValueError(f"{what} must be a vector of {self.dim} values in [0, 1]")
        return x

    def _base_state(self) -> dict[str, np.ndarray]:
        X, kinds = self.outstanding()
        return {
            "format_version": np.array(st.FORMAT_VERSION),
            "name": st.str_array(self.name),
            "config": st.str_array(self.config.to_json()),
            "dim": np.array(self.dim),
            "rng": st.rng_to_array(self._rng),
            "counters": np.array([self._run, self._asked, self._told, self._block_end]),
            "outstanding_X": X,
            "outstanding_kinds": st.kinds_array(kinds),
            "best_x": st.vector_or_empty(self._best_x),
            "best_fitness": np.array(self._best_f),
        }

    def _load_base(self, arrays: dict[str, np.ndarray]) -> None:
        self._rng = st.rng_from_array(st.require(arrays, "rng"))
        self._run, self._asked, self._told, self._block_end = (
            int(v) for v in st.require(arrays, "counters")
        )
        X = np.array(st.require(arrays, "outstanding_X"), dtype=np.float64).reshape(-1, self.dim)
        self._out_X = list(X)
        self._out_kinds = [str(k) for k in st.require(arrays, "outstanding_kinds")]
        self._best_x = st.vector_or_none(st.require(arrays, "best_x"))
        self._best_f = st.get_float(arrays, "best_fitness")
