"""Which runs still need to run, and from which state (resume, docs/store.md).

A run counts as finished when ``runs.parquet`` records it with status ``ok`` or
``no_transition`` (it ran to the end; failed runs are retried). An unchained chain runs every
unfinished step independently. A chained chain restarts at its first unfinished step from the
previous step's checkpoint; without that checkpoint it restarts from step 0 (rewriting the
same rows, since runs are deterministic). Step 0 of a warm re-tuned chain starts from its
source's state (``warm_states``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from pipeline.jobs import Chain, RunJob
from pipeline.motion.run_status import COMPLETED


@dataclass(frozen=True)
class WorkItem:
    """One run to submit. ``after``: index of the WorkItem whose state it continues (or None);
    ``state``: checkpoint arrays to start from when the previous step finished earlier."""

    job: RunJob
    after: int | None = None
    state: dict[str, np.ndarray] | None = None


def plan(chains: list[Chain], finished: dict[str, dict],
         read_checkpoint: Callable[[str, int], dict | None], *,
         warm_states: dict[str, dict] | None = None) -> list[WorkItem]:
    """Work items for every unfinished run of ``chains``, in submission order.

    warm_states: step-0 run id of a warm re-tuned chain -> the state it starts from
    (``pipeline.runner.warmstart``)."""
    warm = warm_states or {}
    items: list[WorkItem] = []
    for chain in chains:
        done = [finished.get(r.run_id, {}).get("status") in COMPLETED for r in chain.runs]
        if not chain.chained:
            items.extend(WorkItem(r, state=warm.get(r.run_id))
                         for r, d in zip(chain.runs, done) if not d)
            continue
        start = done.index(False) if False in done else len(done)
        state = read_checkpoint(chain.chain_id, start - 1) if 0 < start < len(done) else None
        if 0 < start < len(done) and state is None:
            start = 0
        if start == 0:
            state = warm.get(chain.runs[0].run_id)
        for k in range(start, len(chain.runs)):
            after = len(items) - 1 if k > start else None
            items.append(WorkItem(chain.runs[k], after, state if k == start else None))
    return items
