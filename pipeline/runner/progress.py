"""Progress of a pipeline run, reported to a callback (the CLI renders it; the library never
prints)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Progress:
    """A snapshot: runs done/failed of the total, evaluations done of the total (including runs
    finished by an earlier session, and the evaluations so far of the runs still running), this
    session's evaluations/s and the ETA (s, inf if unknown). ``last``: a one-line description of
    the run that just finished ("" on ticks)."""

    runs_done: int
    runs_failed: int
    runs_total: int
    evals_done: int
    evals_total: int
    elapsed_s: float
    evals_per_s: float
    eta_s: float
    last: str = ""
    nodes_lost: int = 0  # cluster nodes lost during this session
    runs_rerun: int = 0  # runs Ray ran again after their worker or node was lost
    event: str = ""  # a change of the cluster ("node 10.0.0.7 lost: ..."), "" otherwise


ProgressFn = Callable[[Progress], None]


class ProgressTracker:
    """Counts finished runs and evaluations; makes ``Progress`` snapshots."""

    def __init__(self, runs_total: int, evals_total: int, runs_done: int = 0,
                 evals_done: int = 0):
        self.runs_total, self.evals_total = runs_total, evals_total
        self.runs_done, self.evals_done, self.runs_failed = runs_done, evals_done, 0
        self.nodes_lost = self.runs_rerun = 0
        self._session_evals = 0
        self._t0 = time.perf_counter()

    def finished(self, planned: int, evaluations: int, failed: bool) -> None:
        """A run finished: ``planned`` samples leave the to-do count, ``evaluations`` were made."""
        self.runs_done += 1
        self.runs_failed += int(failed)
        self.evals_done += planned
        self._session_evals += evaluations

    def snapshot(self, last: str = "", *, in_flight: int = 0, event: str = "") -> Progress:
        """``in_flight``: evaluations made so far by the runs still running (counted as done
        here, so the numbers move within long runs)."""
        elapsed = time.perf_counter() - self._t0
        rate = (self._session_evals + in_flight) / elapsed if elapsed > 0 else 0.0
        left = max(self.evals_total - self.evals_done - in_flight, 0)
        eta = left / rate if rate > 0 else (0.0 if left == 0 else math.inf)
        return Progress(self.runs_done, self.runs_failed, self.runs_total,
                        self.evals_done + in_flight, self.evals_total, elapsed, rate, eta, last,
                        self.nodes_lost, self.runs_rerun, event)
