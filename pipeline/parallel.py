"""Independent tasks side by side in worker processes: the export's transitions, the report's.

A transition's export (simulate its best run again, search the cut, measure every candidate
against the crossfade, encode its files) and the report's rebuild of it depend on nothing but
that transition's own run, so a graph's transitions are worked on in parallel on the
machine's cores: ``map_ordered`` runs ``fn(item)`` for every item in a pool of ``workers``
processes (``spawn``: a fresh interpreter, never a fork of a driver that holds Ray's threads)
and returns the results in the items' order, whatever order they finish in, so what is written
does not depend on the number of workers. ``workers=1`` runs in this process (no pool). ``fn``
must be a module-level function whose items and results pickle (plain data, the package's own
dataclasses); a PipelineError it raises is handed back with its item (the others go on), any
other exception is raised.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
from typing import Callable, Sequence, TypeVar

from pipeline.errors import ConfigError, PipelineError

T = TypeVar("T")
R = TypeVar("R")


def default_workers(n_tasks: int) -> int:
    """As many processes as this process may use cores, never more than the tasks (>= 1)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(cores, n_tasks))


def check_workers(workers) -> int | None:
    """``workers`` checked: None (one per core) or an int >= 1."""
    if workers is None:
        return None
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"expected a number of worker processes >= 1, got {workers!r}",
                          field="--workers")
    return workers


def _one(fn: Callable[[T], R], item: T) -> tuple[R | None, PipelineError | None]:
    try:
        return fn(item), None
    except PipelineError as exc:  # a recorded outcome (a clip file moved ...): the caller's
        return None, exc


def map_ordered(fn: Callable[[T], R], items: Sequence[T], *, workers: int | None = None,
                progress_fn: Callable[[int, int, T], None] | None = None
                ) -> list[tuple[R | None, PipelineError | None]]:
    """``[(fn(item), None) ...]`` on ``workers`` processes (None: one per core), in the
    items' order; an item whose ``fn`` raised a PipelineError gets ``(None, error)``, any other
    exception is raised here. ``progress_fn(done, total, item)`` is called here, as each task
    ends."""
    items = list(items)
    n = default_workers(len(items)) if workers is None else max(1, min(workers, len(items)))
    out: list = [None] * len(items)
    if n <= 1:
        for k, item in enumerate(items):
            out[k] = _one(fn, item)
            if progress_fn is not None:
                progress_fn(k + 1, len(items), item)
        return out
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(n, mp_context=ctx) as pool:
        futures = {pool.submit(_one, fn, item): k for k, item in enumerate(items)}
        for done, future in enumerate(concurrent.futures.as_completed(futures), start=1):
            k = futures[future]
            out[k] = future.result()  # the child's exception (not a PipelineError) is raised
            if progress_fn is not None:
                progress_fn(done, len(items), items[k])
    return out
