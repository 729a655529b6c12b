"""Worker side of a run: build (or reuse) the problem, run the sampler, return rows and state.

``execute_run`` is a plain function (no Ray import) that a Ray task calls; it is deterministic
given the job and the previous step's sampler state, so a retried task returns the same rows.
Problems are cached per worker process (``problem_for``), so a worker builds its MuJoCo model
once per transition and reuses it across tasks. Any exception becomes a failed outcome with a
reason; it never escapes (a dead worker is Ray's to retry).
"""

from __future__ import annotations

import functools
import importlib
import importlib.metadata
import os
import socket
import time
import traceback
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from pipeline.jobs import RunJob
from pipeline.manifest.model import CHAINED_SAMPLERS

DEFAULT_FACTORY = "pipeline.motion:build_problem"
_CACHE_SIZE = 8
_PROBLEMS: "OrderedDict[tuple[str, Any], Any]" = OrderedDict()


@dataclass
class RunOutcome:
    """What a worker returns for one run (plain data; the driver writes it to the store).

    curves: index/fitness/best_so_far/kind/status/wall_time arrays of length ``evaluations``.
    best: the best sample's goal parts (EvalResult.parts()); best_x: (D,) or None.
    Times: started_at/finished_at (epoch s), wall_s, cpu_s (process CPU), eval_cpu_s.
    """

    run_id: str
    status: str = "ok"
    reason: str = ""
    dim: int = 0
    evaluations: int = 0
    discarded: int = 0
    curves: dict[str, np.ndarray] = field(default_factory=dict)
    best_x: np.ndarray | None = None
    best: dict[str, Any] = field(default_factory=dict)
    best_index: int = -1
    started_at: float = 0.0
    finished_at: float = 0.0
    wall_s: float = 0.0
    cpu_s: float = 0.0
    eval_cpu_s: float = 0.0
    worker: str = ""
    versions: dict[str, str] = field(default_factory=dict)
    attempt: int = 0  # Ray's attempt number: > 0 when the run ran again (worker or node lost)


def problem_for(spec, factory: str = DEFAULT_FACTORY):
    """The problem of ``spec`` from this process's LRU cache (built by ``factory`` on a miss)."""
    key = (factory, spec)
    if key in _PROBLEMS:
        _PROBLEMS.move_to_end(key)
        return _PROBLEMS[key]
    module, _, name = factory.partition(":")
    problem = getattr(importlib.import_module(module), name)(spec)
    _PROBLEMS[key] = problem
    while len(_PROBLEMS) > _CACHE_SIZE:
        _PROBLEMS.popitem(last=False)
    return problem


def make_job_sampler(job: RunJob, dim: int, prev_state: dict | None):
    """A fresh sampler for the job, the previous step's sampler reloaded from its state, or
    (a warm re-tuned run, ``job.warm_from``) the source run's sampler with the job's config."""
    from pipeline.samplers import SamplerConfig, load_sampler, make_sampler

    if job.previous:
        if prev_state is None:
            raise RuntimeError(f"previous step {job.previous} of the chain did not finish")
        return load_sampler(prev_state)
    config = SamplerConfig.from_dict({**dict(job.sampler_options),
                                      "n_random": job.settings.random_samples,
                                      "batch_size": job.settings.batch_size})
    if job.warm_from:
        from pipeline.samplers.warm import warm_sampler

        if prev_state is None:
            raise RuntimeError(f"the sampler state of run {job.warm_from} (warm start) is missing")
        return warm_sampler(prev_state, name=job.sampler, dim=dim, config=config)
    return make_sampler(job.sampler, dim, seed=job.seed, config=config)


class _CpuTimer:
    """Wraps ``evaluate_batch`` and adds up the process CPU time spent inside it (s)."""

    def __init__(self, evaluate_batch: Callable):
        self._eval = evaluate_batch
        self.cpu = 0.0

    def __call__(self, X: np.ndarray) -> list:
        c0 = time.process_time()
        try:
            return list(self._eval(X))
        finally:
            self.cpu += time.process_time() - c0


def _fill(out: RunOutcome, result) -> None:
    """Copy an ``OptimizeResult`` into the outcome."""
    n = result.n_evaluations
    out.evaluations = n
    out.discarded = int(np.sum(result.status != "ok"))
    out.curves = {"index": result.index.astype(np.int32), "fitness": result.fitness,
                  "best_so_far": result.best_so_far, "kind": result.kind,
                  "status": result.status, "wall_time": result.wall_s}
    out.best_index = int(np.argmax(result.fitness)) if n else -1
    out.best = result.best_parts() if n else {}
    out.best_x = None if result.best_x is None else np.asarray(result.best_x, np.float64)


def execute_run(job: RunJob, prev_state: dict | None, factory: str = DEFAULT_FACTORY, *,
                progress_fn: Callable[[int], None] | None = None
                ) -> tuple[RunOutcome, dict | None]:
    """Run ``job`` (continuing ``prev_state`` when the job has a previous step).

    ``progress_fn(evaluations)`` is told this run's evaluation count after every batch.
    Returns (outcome, sampler state arrays for the next step, or None when the job's sampler
    does not chain or the run failed).
    """
    from pipeline.samplers import optimize

    t0, c0 = time.perf_counter(), time.process_time()
    out = RunOutcome(job.run_id, started_at=time.time(), worker=_worker_id(),
                     versions=dict(_versions()))
    state = None
    try:
        problem = problem_for(job.spec, factory)
        out.dim = int(problem.dim)
        sampler = make_job_sampler(job, out.dim, prev_state)
        sampler.begin_run(problem.initial_guess())
        timer = _CpuTimer(problem.evaluate_batch)
        # optimize counts this run's evaluations (its budget is per run)
        tell = None if progress_fn is None else (lambda done, _budget, _best: progress_fn(done))
        result = optimize(problem, sampler, job.settings.samples,
                          batch_size=job.settings.batch_size, evaluate_batch=timer,
                          progress_fn=tell)
        _fill(out, result)
        out.status, out.reason = _run_status(problem, job, out.best)
        out.eval_cpu_s = timer.cpu
        if job.sampler in CHAINED_SAMPLERS:
            state = sampler.state_arrays()
    except Exception as exc:  # recorded as a failed run; the chain's later steps fail too
        out.status, out.reason = "failed", _reason(exc)
        out.curves, out.best_x, state = {}, None, None
    out.finished_at = time.time()
    out.wall_s = time.perf_counter() - t0
    out.cpu_s = time.process_time() - c0
    return out, state


def _run_status(problem, job: RunJob, best: dict) -> tuple[str, str]:
    """``pipeline.motion.run_status.judge`` for transition problems; other problems (a factory's
    test landscapes) have no hard cut and stay "ok"."""
    from pipeline.motion.run_status import RUN_OK, judge

    hard_cut = getattr(problem, "hard_cut", None)
    if hard_cut is None:
        return RUN_OK, ""
    spec = job.spec
    return judge(best, hard_cut().fitness, getattr(spec, "min_duration", 0.0),
                 sigma_j=spec.sigmas.J)


def _reason(exc: Exception) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {os.path.basename(frames[-1].filename)}:{frames[-1].lineno})" if frames else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _worker_id() -> str:
    """``<node ip>:<pid>``: Ray's node address inside a Ray worker, else the host name."""
    import sys

    ray = sys.modules.get("ray")
    if ray is not None and ray.is_initialized():
        host = ray.util.get_node_ip_address()
    else:
        host = socket.gethostname()
    return f"{host}:{os.getpid()}"


@functools.cache
def _versions() -> dict[str, str]:
    """Versions of the package, MuJoCo and Ray, read from the installed distributions' metadata
    (no import: a plain process that never imported Ray would pay a second for it)."""
    import pipeline

    out = {"package": pipeline.__version__}
    for dist in ("mujoco", "ray"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:  # not installed on this worker: ""
            out[dist] = ""
    return out
