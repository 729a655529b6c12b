"""How busy the workers were: the idle share of worker time before the last run finished.

From the runs' own start and finish times (``RunOutcome.started_at`` / ``finished_at``, epoch
seconds, taken by the worker around the whole run including the problem build): the window is
the first start to the last finish, the capacity ``cpus x window``, the busy time the sum of the
runs' spans. What is left is idle: gaps between tasks, the driver's latency, and above all the
tail where fewer runs are left than workers (chains finishing step by step).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable


@dataclass(frozen=True)
class Utilization:
    """``window_s``: first start to last finish (s); ``busy_s``: summed run time (s);
    ``idle_share``: 1 - busy / (cpus x window), in [0, 1]."""

    cpus: int
    runs: int
    window_s: float
    busy_s: float
    idle_share: float


def utilization(spans: Iterable[tuple[float, float]], cpus: int) -> Utilization:
    """The idle share of ``cpus`` workers over ``spans`` ((start, finish) epoch s per run)."""
    spans = [(float(a), float(b)) for a, b in spans if b >= a > 0]
    if not spans or cpus < 1:
        return Utilization(max(cpus, 0), len(spans), 0.0, 0.0, 0.0)
    window = max(b for _, b in spans) - min(a for a, _ in spans)
    busy = sum(b - a for a, b in spans)
    capacity = cpus * window
    idle = min(max(1.0 - busy / capacity, 0.0), 1.0) if capacity > 0 else 0.0
    return Utilization(cpus, len(spans), window, busy, idle)


def utilization_of_runs(runs, cpus: int | None = None) -> Utilization:
    """The same from a ``runs.parquet`` frame (``started_at`` / ``finished_at`` columns);
    ``cpus`` defaults to the rows' ``cluster_cpus``."""
    ok = runs.dropna(subset=["started_at", "finished_at"])
    spans = zip((t.timestamp() for t in ok["started_at"]),
                (t.timestamp() for t in ok["finished_at"]))
    if cpus is None:
        cpus = int(ok["cluster_cpus"].max()) if len(ok) else 0
    return utilization(spans, cpus)
