"""Turn a job and its worker outcome into store rows (``runs.parquet`` row, curve columns)."""

from __future__ import annotations

import math
from datetime import datetime, timezone
from typing import Any

import numpy as np

from pipeline.jobs import RunJob, spec_to_json
from pipeline.runner.worker import RunOutcome
from pipeline.store import DIGEST_COLUMNS

_PARTS = ("f_E", "mu_P", "mu_R", "mu_V", "mu_J", "mu_D")


def curve_columns(job: RunJob, out: RunOutcome) -> dict[str, Any]:
    """Columns for ``RunStore.write_curves`` (partition columns excluded)."""
    n = out.evaluations
    c = out.curves
    return {"run_id": [job.run_id] * n, "chain_id": [job.chain_id] * n,
            "transition": [job.transition] * n, "step": np.full(n, job.step, np.int32),
            "value": np.full(n, job.value), "repeat": np.full(n, job.repeat, np.int32),
            "index": c["index"], "fitness": c["fitness"], "best_so_far": c["best_so_far"],
            "kind": [str(k) for k in c["kind"]], "status": [str(s) for s in c["status"]],
            "wall_time": c["wall_time"]}


def _utc(epoch: float) -> datetime | None:
    return datetime.fromtimestamp(epoch, tz=timezone.utc) if epoch else None


def _num(value: Any, default: float = math.nan) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return default


def job_row(job: RunJob) -> dict[str, Any]:
    """The resolved-parameter half of a runs.parquet row."""
    s, sg = job.spec, job.spec.sigmas
    return {
        "run_order": job.order, "run_id": job.run_id, "chain_id": job.chain_id,
        "previous_run_id": job.previous, "transition": job.transition, "source": job.source,
        "target": job.target, "schedule": job.schedule, "vary": job.vary, "step": job.step,
        "n_steps": job.n_steps, "value": job.value, "sampler": job.sampler,
        "repeat": job.repeat, "seed": job.seed, "samples": job.settings.samples,
        "random_samples": job.settings.random_samples, "batch_size": job.settings.batch_size,
        "control_points": s.control_points, "dim": 34 * s.control_points,
        "sigma_P": sg.P, "sigma_R": sg.R, "sigma_V": sg.V, "sigma_J": sg.J, "sigma_D": sg.D,
        "root_forward": s.root_offset[0], "root_left": s.root_offset[1], "heading": s.heading,
        "source_clip": s.source.clip, "source_at": s.source.at, "target_clip": s.target.clip,
        "target_at": s.target.at, "spec_json": spec_to_json(s), "warm_from": job.warm_from,
    }


def run_row(job: RunJob, out: RunOutcome, *, best_path: str, checkpoint_path: str,
            cluster_cpus: int) -> dict[str, Any]:
    """A full runs.parquet row (see docs/store.md)."""
    row = job_row(job)
    b = out.best
    row.update({
        "dim": out.dim or row["dim"], "status": out.status, "reason": out.reason,
        "evaluations": out.evaluations, "discarded": out.discarded,
        "best_fitness": _num(b.get("fitness")),
        **{f"best_{p}": _num(b.get(p)) for p in _PARTS},
        "best_i_max": int(b.get("i_max", -1)), "best_t_max": _num(b.get("t_max")),
        "best_index": out.best_index, "best_path": best_path,
        "checkpoint_path": checkpoint_path,
        "started_at": _utc(out.started_at), "finished_at": _utc(out.finished_at),
        "wall_s": out.wall_s, "cpu_s": out.cpu_s, "eval_cpu_s": out.eval_cpu_s,
        "evals_per_s": out.evaluations / out.wall_s if out.wall_s > 0 else math.nan,
        "worker": out.worker, "attempt": out.attempt, "cluster_cpus": cluster_cpus,
        "package_version": out.versions.get("package", ""),
        "mujoco_version": out.versions.get("mujoco", ""),
        "ray_version": out.versions.get("ray", ""),
        # filled by RunStore.record_run from what it wrote for the run
        **dict.fromkeys(DIGEST_COLUMNS),
    })
    return row


def failed_outcome(job: RunJob, reason: str) -> RunOutcome:
    """An outcome for a run whose task never returned (worker lost, upstream step failed)."""
    return RunOutcome(job.run_id, status="failed", reason=reason)
