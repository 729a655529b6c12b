"""Lazy submission: which planned run goes to Ray next, and when (no Ray import; pure logic).

Submitting every run up front lets Ray run them first come, first served: a chain's next step,
ready only when its previous step finishes, queues behind every independent run submitted
before it, so at the end of a manifest the chains finish step by step while workers sit idle.
Instead the driver keeps only about as many runs in flight as the cluster has CPUs and picks
each next run itself:

- successors first: when a chain step finishes, its next step is the next run submitted (it
  takes the freed worker; the chain is on the manifest's critical path);
- then the costliest remaining chain (evaluations of the run and every later step of its chain,
  descending; ties in manifest order), so long chains start at once and short independent runs
  fill the gaps at the end (longest processing time first);
- ``cpus + 1`` runs in flight while no running run has a successor waiting: one run queued in
  Ray takes a freed worker without waiting for the driver. While a chain step runs, the limit
  is ``cpus``: a queued run would take the worker its successor needs.

The order changes nothing in the results: every run is deterministic given its job and its
previous step's state, which the successor receives as the same object reference as before.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

from pipeline.runner.plan import WorkItem


@dataclass(frozen=True)
class SchedulerStats:
    """How a schedule went: runs submitted, the most in flight at once, successors submitted
    straight after their previous step finished."""

    submitted: int
    max_in_flight: int
    successors: int


class LazyScheduler:
    """Hands out the indices of ``items`` (a ``plan`` result) in submission order.

    ``take()`` returns the indices to submit now; ``finished(i)`` marks item ``i`` done (its
    successor, if any, becomes ready). An item's ``after`` must point at an earlier item.
    """

    def __init__(self, items: list[WorkItem], cpus: int):
        self.cpus = max(int(cpus), 1)
        self._items = items
        self._next: dict[int, int] = {it.after: i for i, it in enumerate(items)
                                      if it.after is not None}
        self._cost = self._chain_costs(items)
        self._ready: list[tuple[int, int]] = []  # heap of (-remaining cost, index)
        self._successors: list[int] = []  # ready successors, submitted before anything else
        for i, it in enumerate(items):
            if it.after is None:
                heapq.heappush(self._ready, (-self._cost[i], i))
        self._running: set[int] = set()
        self._submitted = self._max_in_flight = self._n_successors = 0

    @staticmethod
    def _chain_costs(items: list[WorkItem]) -> list[int]:
        """Evaluations of each item plus those of every later step of its chain."""
        cost = [it.job.settings.samples for it in items]
        for i in range(len(items) - 1, -1, -1):  # successors come after their predecessor
            after = items[i].after
            if after is not None:
                cost[after] += cost[i]
        return cost

    def limit(self) -> int:
        """Runs allowed in flight now (see the module docstring)."""
        waiting = any(i in self._next for i in self._running)
        return self.cpus if waiting else self.cpus + 1

    def take(self) -> list[int]:
        """Indices of the items to submit now, in order."""
        out: list[int] = []
        while (self._successors or self._ready) and len(self._running) < self.limit():
            if self._successors:
                i = self._successors.pop(0)
                self._n_successors += 1
            else:
                i = heapq.heappop(self._ready)[1]
            self._running.add(i)
            out.append(i)
        self._submitted += len(out)
        self._max_in_flight = max(self._max_in_flight, len(self._running))
        return out

    def finished(self, i: int) -> None:
        """Item ``i`` returned (ok or failed): free its slot and release its successor."""
        self._running.discard(i)
        if i in self._next:
            self._successors.append(self._next[i])

    def has_successor(self, i: int) -> bool:
        return i in self._next

    @property
    def in_flight(self) -> set[int]:
        return set(self._running)

    @property
    def pending(self) -> int:
        """Items not yet submitted."""
        return len(self._items) - self._submitted

    def stats(self) -> SchedulerStats:
        return SchedulerStats(self._submitted, self._max_in_flight, self._n_successors)
