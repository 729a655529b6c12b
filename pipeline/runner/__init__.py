"""Ray execution of a manifest: chains of dependent tasks, resume, progress (docs/store.md).

``run_manifest(manifest, out_dir, ...)`` is the whole pipeline run: check the run directory
(a directory of another manifest's run grows incrementally, ``runner.incremental``; ``force``
discards it), take its lock (one writer per directory) before planning, connect to Ray
(embedded on loopback, or ``address``), write ``manifest.resolved.toml`` and ``versions.json``,
verify the files of the runs it keeps (re-running the damaged ones), then run every unfinished
run and record it. Progress goes to ``progress_fn``, findings to ``notify``; nothing here
prints.
"""

from __future__ import annotations

import importlib
import platform
from pathlib import Path
from typing import Callable

import pipeline
from pipeline.jobs import expand
from pipeline.manifest import Manifest, dumps_toml, fingerprint, to_dict
from pipeline.runner.progress import Progress, ProgressFn
from pipeline.runner.worker import DEFAULT_FACTORY
from pipeline.lock import RunDirLock
from pipeline.store import RunStore
from pipeline.verify import verify_runs

__all__ = ["DEFAULT_FACTORY", "Progress", "ProgressFn", "RunSummary", "repair", "resolved_text",
           "run_manifest", "versions"]


def versions() -> dict[str, str]:
    """Versions of the package and the libraries results depend on (for versions.json)."""
    out = {"package": pipeline.__version__, "python": platform.python_version()}
    for mod in ("numpy", "mujoco", "ray", "pyarrow"):
        try:
            out[mod] = importlib.import_module(mod).__version__
        except ImportError:
            out[mod] = ""
    return out


def split_sizes(manifest: Manifest) -> dict:
    """``budget_scale`` and ``repeats`` (``--budget-scale``, ``--repeats``), where applied."""
    out: dict = {}
    if manifest.budget_scale != 1:
        out["budget_scale"] = manifest.budget_scale
    if manifest.repeats_set:
        out["repeats"] = manifest.repeats_set
    return out


def resolved_text(manifest: Manifest, fp: str) -> str:
    """``manifest.resolved.toml``: the resolved manifest plus a ``[pipeline]`` table."""
    data = to_dict(manifest)
    data["pipeline"] = {"fingerprint": fp, "version": pipeline.__version__,
                        "scale": manifest.scale, **split_sizes(manifest),
                        "source": manifest.source}
    return dumps_toml(data, header="Written by `python -m pipeline run`: the manifest with "
                                   "every default applied.\nIt is itself a valid manifest.")


def run_manifest(manifest: Manifest, out_dir: str | Path, *, address: str | None = None,
                 workers: int | None = None, force: bool = False,
                 progress_fn: ProgressFn | None = None, factory: str = DEFAULT_FACTORY,
                 keep_checkpoints: bool = False, prune: bool = False,
                 plan_fn: Callable | None = None, notify: Callable[[str], None] | None = None,
                 retry_gate: Callable | None = None):
    """Run ``manifest`` into ``out_dir``; returns a ``RunSummary``.

    A directory of another manifest's run is a library that grows (``runner.incremental``):
    finished runs the manifest still names are kept, changed transitions may start warm
    (``runner.warmstart``), runs it no longer names are retired (deleted after the run with
    ``prune``); ``force`` discards the directory instead. ``plan_fn(delta)`` is told what will
    be kept, run and retired before anything runs. The directory's lock is held from the
    planning on (one writer per directory).

    Raises StoreError (files that are not a run directory, another rig, an unreadable library
    file or warm-start state), LockedError (another driver is writing it) or ClusterError (Ray
    unreachable, a node of other versions) before writing anything, MachineError when the
    machine refuses a write and ClusterLostError when the cluster's head goes away mid-run
    (the directory stays resumable in both). Every kept run's files are verified first and a damaged
    run is run again. ``notify`` hears what was found and done on the way (a stale lock taken
    over, damaged files).
    """
    from pipeline.runner.cluster import ray_session
    from pipeline.runner.incremental import (
        apply_library, load_warm_states, plan_library, prune_library,
    )

    fp = fingerprint(manifest, pipeline.__version__)
    chains = expand(manifest)
    run_ids = {r.run_id for c in chains for r in c.runs}
    store = RunStore(out_dir, notify=notify)
    store.check(fp, force=force, run_ids=run_ids, grow=True)  # refuse before taking the lock
    with RunDirLock(out_dir, notify=notify):
        store.check(fp, force=force, run_ids=run_ids, grow=True)
        delta = plan_library(out_dir, manifest, chains, fp, force=force)
        warm = load_warm_states(out_dir, delta)
        if plan_fn is not None:
            plan_fn(delta)
        with ray_session(address, workers, notify=notify) as cpus:
            from pipeline.runner.driver import run_chains
            from pipeline.runner.retry_phase import run_in_phases

            store.prepare(fp, resolved_text(manifest, fp),
                          {"manifest": manifest.name, "source": manifest.source,
                           "scale": manifest.scale, **split_sizes(manifest), **versions()},
                          force=force,
                          run_ids=run_ids, grow=True)
            apply_library(store, delta)
            if repair(store, notify):  # a damaged warm chain's first step needs its state again
                warm = load_warm_states(out_dir, delta, finished=set(store.finished()))
            summary = run_in_phases(
                list(delta.chains),
                lambda chains: run_chains(chains, store, cluster_cpus=cpus, factory=factory,
                                          progress_fn=progress_fn,
                                          keep_checkpoints=keep_checkpoints, warm_states=warm),
                retry_gate, notify=notify)
            if prune and not summary.interrupted:
                prune_library(store, delta)
            return summary


def repair(store: RunStore, notify: Callable[[str], None] | None = None) -> list:
    """Verify every finished run's files; forget the damaged runs so they run again.

    Returns the ``pipeline.verify.Damage`` found."""
    damaged = verify_runs(store.root, store.finished())
    for d in damaged:
        if notify is not None:
            notify(f"{store.root / d.path}: {d.problem}: run {d.run_id} runs again")
    store.forget({d.run_id for d in damaged})
    return damaged


def __getattr__(name: str):
    if name == "RunSummary":
        from pipeline.runner.driver import RunSummary

        return RunSummary
    raise AttributeError(name)
