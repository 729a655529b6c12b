"""The driver's side of retries (``pipeline.retries``): first runs first, then each level of
retries for the transitions the gate names.

``run_in_phases(chains, run, gate)`` runs every chain that is not a retry, then, level by
level (a transition's first retry, its second ...), asks ``gate(transitions)`` which of the
transitions with a retry at that level still need one and runs only theirs. Without a gate no
retry runs (a caller that cannot judge clips runs the first runs only). The rows of each
phase are in ``runs.parquet`` before the gate is asked (``run`` flushes the store), so the
gate judges the finished runs, and a resume, which finds them finished, decides the same.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Callable, Iterable

from pipeline.jobs import Chain

Gate = Callable[[list[str]], Iterable[str]]


def levels(chains: list[Chain]) -> list[list[Chain]]:
    """The retry chains grouped by level: a transition's k-th retry is in group k - 1."""
    seen: dict[str, int] = {}
    out: list[list[Chain]] = []
    for chain in chains:  # expand lists retries in repeat order per transition
        if not chain.retry:
            continue
        name = chain.runs[0].transition
        k = seen.get(name, 0)
        seen[name] = k + 1
        while len(out) <= k:
            out.append([])
        out[k].append(chain)
    return out


def run_in_phases(chains: list[Chain], run: Callable[[list[Chain]], object],
                  gate: Gate | None, *, notify: Callable[[str], None] | None = None):
    """Run ``chains`` (``run(chains)`` returns a ``RunSummary``): the first runs, then the
    retries the gate asks for; returns the summaries merged."""
    summary = run([c for c in chains if not c.retry])
    if gate is None or getattr(summary, "interrupted", False):
        return summary
    for k, level in enumerate(levels(chains), 1):
        names = list(dict.fromkeys(c.runs[0].transition for c in level))
        t0 = time.perf_counter()
        try:
            needed = set(gate(names))
        except KeyboardInterrupt:  # Ctrl-C while judging: an interrupted run, resumable
            summary.interrupted = True
            break
        todo = [c for c in level if c.runs[0].transition in needed]
        if notify is not None:
            notify(f"retry {k}: {len(needed)} of {len(names)} transitions do not ship physics "
                   f"better yet (judged in {time.perf_counter() - t0:.0f} s); "
                   f"{'running ' + str(len(todo)) + ' run(s)' if todo else 'none'}")
        if not todo:
            break
        summary = merge(summary, run(todo))
        if summary.interrupted:
            break
    return summary


def merge(a, b):
    """Two ``RunSummary``s of one ``run_manifest`` as one (counts and lists added, the
    cluster's figures the larger)."""
    out = dataclasses.replace(a)
    for f in ("runs_total", "runs_skipped", "runs_done", "runs_failed", "evaluations",
              "wall_s", "runs_rerun"):
        setattr(out, f, getattr(a, f) + getattr(b, f))
    for f in ("failures", "no_transition", "spans", "nodes_lost", "nodes_joined"):
        setattr(out, f, list(getattr(a, f)) + list(getattr(b, f)))
    out.interrupted = a.interrupted or b.interrupted
    out.cluster_cpus = max(a.cluster_cpus, b.cluster_cpus)
    out.max_in_flight = max(a.max_in_flight, b.max_in_flight)
    return out
