"""``optimize``: drive one run of a sampler on a problem, one batch of evaluations at a time.

The caller owns the chain: it calls ``sampler.begin_run(problem.initial_guess())`` before
each run (``optimize`` never does, so a resumed sampler is not reset), then ``optimize``.

``budget`` is the run's total number of evaluations: ``optimize`` evaluates until the sampler
has told ``budget`` samples in the current run, so calling it on a sampler restored from a
mid-run checkpoint finishes that run (samples asked but not told before the checkpoint are
evaluated first). Row indices are run-local sample indices, so the rows of an interrupted and
resumed run concatenate to an uninterrupted run's rows.

Each batch is at most ``batch_size`` samples and never crosses a sampler block (see
``pipeline.samplers.base``), so the samples and fitness values do not depend on
``batch_size``, on the order in which ``evaluate_batch`` computes a batch, or on how many
workers share it: ``evaluate_batch`` only has to return results in the order of its rows.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from pipeline.motion.result import STATUS_INVALID, STATUS_OK, EvalResult
from pipeline.samplers.base import Sampler

ProgressFn = Callable[[int, int, float], None]


class Problem(Protocol):
    """What ``optimize`` needs of a problem (physics or synthetic)."""

    dim: int

    def initial_guess(self) -> np.ndarray: ...

    def evaluate_batch(self, X: np.ndarray) -> Sequence[EvalResult | float]: ...


@dataclass(frozen=True)
class OptimizeResult:
    """Per-evaluation rows of one ``optimize`` call (numpy columns, all of length n) and the best.

    index: run-local sample index (int64); fitness, best_so_far: float64 (best_so_far counts
    only samples evaluated in this run, including those before a resume); kind, status, reason:
    unicode; wall_s: seconds since the call started when the sample's batch finished.
    best_x/best_fitness: the sampler's best of the run so far; best_result: its EvalResult when
    it was evaluated in this call as an EvalResult (None for plain floats or an earlier call).
    """

    index: np.ndarray
    fitness: np.ndarray
    best_so_far: np.ndarray
    kind: np.ndarray
    status: np.ndarray
    reason: np.ndarray
    wall_s: np.ndarray
    best_x: np.ndarray | None
    best_fitness: float
    best_result: EvalResult | None = None
    columns: tuple[str, ...] = field(
        default=("index", "fitness", "best_so_far", "kind", "status", "reason", "wall_s"),
        repr=False,
    )

    @property
    def n_evaluations(self) -> int:
        return len(self.index)

    def best_parts(self) -> dict[str, Any]:
        """The best's goal parts (EvalResult fields), or just its fitness."""
        if self.best_result is not None:
            return self.best_result.parts()
        return {"fitness": self.best_fitness}

    def to_frame(self):
        """The rows as a pandas DataFrame (pandas imported lazily)."""
        import pandas as pd

        return pd.DataFrame({name: getattr(self, name) for name in self.columns})


def optimize(
    problem: Problem,
    sampler: Sampler,
    budget: int,
    *,
    batch_size: int = 32,
    evaluate_batch: Callable[[np.ndarray], Sequence[EvalResult | float]] | None = None,
    progress_fn: ProgressFn | None = None,
) -> OptimizeResult:
    """Evaluate the sampler's samples until its current run has ``budget`` evaluations.

    evaluate_batch(X (n, D)) -> n results in row order (EvalResult or float); default
    ``problem.evaluate_batch``. progress_fn(done, budget, best_fitness) is called per batch.
    """
    if sampler.run_index < 0:
        raise RuntimeError("call sampler.begin_run(problem.initial_guess()) before optimize()")
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise ValueError(f"batch_size must be an integer >= 1, got {batch_size!r}")
    evaluate = problem.evaluate_batch if evaluate_batch is None else evaluate_batch
    rows = _Rows(sampler.best_fitness, sampler.n_evaluated)
    start = time.perf_counter()
    X, kinds = sampler.outstanding()  # from a mid-batch checkpoint
    if len(X) == 0:
        X, kinds = _next_batch(sampler, budget, batch_size)
    while len(X):
        results = evaluate(X)
        fitness, status, reason = unpack_results(results, len(X))
        sampler.tell(X, fitness)
        rows.add(fitness, kinds, status, reason, results, time.perf_counter() - start)
        if progress_fn is not None:
            progress_fn(sampler.n_evaluated, budget, sampler.best_fitness)
        X, kinds = _next_batch(sampler, budget, batch_size)
    return rows.result(sampler)


def _next_batch(sampler: Sampler, budget: int, batch_size: int) -> tuple[np.ndarray, list[str]]:
    n = min(batch_size, budget - sampler.n_evaluated, sampler.max_ask())
    if n <= 0:
        return np.zeros((0, sampler.dim)), []
    return sampler.ask(n)


def unpack_results(
    results: Sequence[EvalResult | float], n: int
) -> tuple[np.ndarray, list[str], list[str]]:
    """(fitness (n,), status, reason) from EvalResults or plain numbers.

    A non-finite plain number becomes fitness 0 with status ``invalid`` (a run never crashes on
    one bad sample); a negative fitness is a bug in the problem and raises ValueError.
    """
    if len(results) != n:
        raise ValueError(f"evaluate_batch returned {len(results)} results for {n} samples")
    fitness = np.empty(n, dtype=np.float64)
    status, reason = [STATUS_OK] * n, [""] * n
    for i, r in enumerate(results):
        if isinstance(r, EvalResult):
            fitness[i], status[i], reason[i] = r.fitness, r.status, r.reason
        else:
            fitness[i] = float(r)
        if not math.isfinite(fitness[i]):
            fitness[i], status[i], reason[i] = 0.0, STATUS_INVALID, "non-finite fitness"
        elif fitness[i] < 0.0:
            raise ValueError(f"fitness must be >= 0, got {fitness[i]} for sample {i} of a batch")
    return fitness, status, reason


class _Rows:
    """Accumulates the per-evaluation columns of one optimize call."""

    def __init__(self, best_before: float, first_index: int):
        self._best = best_before
        self._next = first_index
        self._cols: dict[str, list] = {k: [] for k in ("index", "fitness", "best_so_far", "kind",
                                                       "status", "reason", "wall_s")}
        self._best_result: EvalResult | None = None

    def add(self, fitness: np.ndarray, kinds: list[str], status: list[str], reason: list[str],
            results: Sequence[EvalResult | float], wall: float) -> None:
        c = self._cols
        for i, f in enumerate(fitness.tolist()):
            if f > self._best:  # strict, like the sampler: the earliest of equal maxima
                self._best = f
                r = results[i]
                self._best_result = r if isinstance(r, EvalResult) else None
            c["index"].append(self._next)
            c["best_so_far"].append(self._best)
            self._next += 1
        c["fitness"].extend(fitness.tolist())
        c["kind"].extend(kinds)
        c["status"].extend(status)
        c["reason"].extend(reason)
        c["wall_s"].extend([wall] * len(fitness))

    def result(self, sampler: Sampler) -> OptimizeResult:
        c = self._cols
        return OptimizeResult(
            index=np.asarray(c["index"], dtype=np.int64),
            fitness=np.asarray(c["fitness"], dtype=np.float64),
            best_so_far=np.asarray(c["best_so_far"], dtype=np.float64),
            kind=np.asarray(c["kind"], dtype="<U8"),
            status=np.asarray(c["status"], dtype="<U16"),
            reason=np.asarray(c["reason"], dtype=np.str_),
            wall_s=np.asarray(c["wall_s"], dtype=np.float64),
            best_x=sampler.best_x,
            best_fitness=sampler.best_fitness,
            best_result=self._best_result,
        )
