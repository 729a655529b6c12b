"""Run health: how the runs went (counts by status and reason, evaluations, time, workers,
versions), from runs.parquet, the curves' discarded samples and versions.json.

Times: ``span_s`` is the wall clock from the first run's start to the last run's finish (what a
user waited, across resumed sessions it includes the pauses); ``run_s`` adds up the runs' own
wall times (CPU-seconds of work when runs overlap on several workers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from reports.data import RunData


@dataclass(frozen=True)
class Health:
    runs_total: int
    runs_ok: int
    runs_failed: int  # every run not ok, no_transition ones included
    by_reason: list[tuple[str, str, int]]  # (status, reason, runs)
    failed_runs: pd.DataFrame
    evaluations: int
    discarded: dict[str, int]
    span_s: float
    run_s: float
    evals_per_s: float  # evaluations / span
    workers: list[str]
    cluster_cpus: int
    versions: list[tuple[str, str]] = field(default_factory=list)
    runs_rerun: int = 0  # runs Ray ran again after their worker or node was lost (attempt > 0)
    nodes_lost: list[str] = field(default_factory=list)  # cluster.json, every session


def health_of(data: RunData) -> Health:
    r = data.runs
    ok = r["status"] == "ok"
    reasons = (r.assign(reason=r["reason"].fillna(""))
               .groupby(["status", "reason"], sort=True).size().reset_index(name="runs"))
    span = _span_s(r)
    evals = int(r["evaluations"].fillna(0).sum())
    cpus = r["cluster_cpus"].dropna()
    failed_cols = ["transition", "schedule", "step", "value", "sampler", "repeat", "run_id",
                   "reason"]
    return Health(
        runs_total=len(r), runs_ok=int(ok.sum()), runs_failed=int((~ok).sum()),
        by_reason=[(str(a), str(b), int(c)) for a, b, c in reasons.itertuples(index=False)],
        failed_runs=r.loc[~ok, failed_cols].reset_index(drop=True),
        evaluations=evals, discarded=dict(data.discarded), span_s=span,
        run_s=float(r["wall_s"].fillna(0).sum()),
        evals_per_s=evals / span if span > 0 else math.nan,
        workers=sorted(w for w in r["worker"].dropna().unique() if w),
        cluster_cpus=int(cpus.max()) if len(cpus) else 0,
        versions=_versions(data),
        runs_rerun=int((r["attempt"].fillna(0) > 0).sum()) if "attempt" in r else 0,
        nodes_lost=_nodes_lost(data))


def _nodes_lost(data: RunData) -> list[str]:
    """Addresses of the cluster nodes lost while the runs ran (``cluster.json``, written by
    the driver when nodes came or went), in the order they were lost."""
    import json

    try:
        sessions = json.loads((data.root / "cluster.json").read_text()).get("sessions", [])
        return [str(ip) for s in sessions for ip in s.get("nodes_lost", [])]
    except (OSError, ValueError, AttributeError, TypeError):
        return []


def _span_s(r: pd.DataFrame) -> float:
    start, end = r["started_at"].dropna(), r["finished_at"].dropna()
    if not len(start) or not len(end):
        return math.nan
    return float((end.max() - start.min()).total_seconds())


def _versions(data: RunData) -> list[tuple[str, str]]:
    """(name, version) from versions.json, plus any other versions the workers reported."""
    out = [(k, str(v)) for k, v in data.versions.items()
           if k not in ("fingerprint", "manifest", "schema")]
    out.append(("store schema", str(data.versions.get("schema", "?"))))
    for col, name in (("package_version", "package"), ("mujoco_version", "mujoco"),
                      ("ray_version", "ray")):
        seen = sorted(v for v in data.runs[col].dropna().unique() if v) if col in data.runs else []
        known = dict(out).get(name)
        extra = [v for v in seen if v != known]
        if extra:
            out.append((f"{name} on workers", ", ".join(seen)))
    return out


def format_duration(seconds: float) -> str:
    """``1 h 02 min``, ``3 min 05 s``, ``12.3 s``; ``-`` when unknown."""
    if not (isinstance(seconds, (int, float, np.floating)) and math.isfinite(seconds)):
        return "-"
    s = float(seconds)
    if s < 60:
        return f"{s:.1f} s"
    m, sec = divmod(int(round(s)), 60)
    if m < 60:
        return f"{m} min {sec:02d} s"
    h, m = divmod(m, 60)
    return f"{h} h {m:02d} min"
