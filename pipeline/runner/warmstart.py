"""Warm re-tuning: a changed transition's new chain starts from its earlier run's last state.

The thesis's sequential sampler exists for re-tuning: when a goal parameter changes, the next
run starts from the samples of the previous one (stale, re-evaluated when chosen). Across
manifest edits the run directory plays the part of the chain: when a re-run's chain of a
transition is new (its goals changed) and the directory holds an earlier chain of the same
transition, schedule, sampler and repeat whose sampler carries state (``CHAINED_SAMPLERS``),
the new chain's step 0 starts from the state the earlier chain's last finished step ended with
(``pipeline.samplers.warm``): the kd-tree's samples marked stale, ``cma-warm``'s mean, step
size and covariance, ``restart-best``'s best.

A warm start happens only for a *re-tuning*: the earlier run solved the same problem (same rig,
states, environment and control points K, so the same D) under other goals (sigmas, root
offset, heading, penalties, velocity window, min_duration). Any other change (K, a clip, the
budget alone, the sampler options, the package version) starts cold, and ``validate`` says why.
``warm_start = false`` on a transition (or in ``[defaults]``) turns it off.

The earlier chain is the one of the directory's current rows (the previous manifest), else the
most recently added retired one (largest run_order). The choice is recorded in
``library.json`` before anything runs and reused on resume, so the same directory and manifest
always give the same rows. The source run enters the new chain's ids (``jobs.with_warm_start``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pipeline.errors import StoreError
from pipeline.jobs import Chain, spec_dict, spec_from_json, with_warm_start
from pipeline.manifest.model import CHAINED_SAMPLERS, Manifest
from pipeline.manifest.resolved import identity
from pipeline.motion.run_status import COMPLETED

PROBLEM_FIELDS = ("rig", "source", "target", "control_points", "environment")
GOAL_FIELDS = ("sigmas", "root_offset", "heading", "head_penalty", "chest_penalty",
               "velocity_window", "min_duration")


@dataclass(frozen=True)
class WarmStart:
    """A new chain's start: the cold chain id it replaces, the run whose last state it
    continues (its chain, step and checkpoint file, relative to the run directory), the
    sampler and D of that state, and what changed ("sigmas.J 200 -> 65", ...). A warm chain
    that ran here before has only the first two and the sampler (step -1). ``digest``: the
    checkpoint's (size in bytes, CRC-32) as its run recorded them (None: not recorded)."""

    cold_chain_id: str
    source_run_id: str
    source_chain_id: str
    source_step: int
    checkpoint: str
    sampler: str
    dim: int
    changes: tuple[str, ...]
    digest: tuple[int, int] | None = None


def chain_key(row) -> tuple[str, str, str, int]:
    """What pairs an earlier chain with a new one: (transition, schedule, sampler, repeat)."""
    return (str(row["transition"]), str(row["schedule"]), str(row["sampler"]),
            int(row["repeat"]))


def _job_key(chain: Chain) -> tuple[str, str, str, int]:
    j = chain.runs[0]
    return (j.transition, j.schedule, j.sampler, j.repeat)


def choose(chains: list[Chain], manifest: Manifest, rows: dict[str, dict],
           retired: dict[str, dict], recorded: dict[str, str], root: Path
           ) -> tuple[dict[str, WarmStart], dict[str, str]]:
    """(cold chain id -> its warm start, cold chain id -> why it starts cold) for the chains
    of ``manifest`` that the directory (``rows``: runs.parquet, ``retired``) does not hold.

    ``recorded``: cold chain id -> source run id of earlier decisions (library.json). Raises
    StoreError when the source run's recorded spec is of another rig (a hand-edited file)."""
    known = {r["chain_id"] for r in (*rows.values(), *retired.values())}
    by_key: dict[tuple, dict[str, list[dict]]] = {}
    for pool, table in ((0, rows), (1, retired)):
        for r in table.values():
            by_key.setdefault(chain_key(r), {}).setdefault(f"{pool}:{r['chain_id']}", []).append(r)
    every = {**retired, **rows}
    starts, cold = {}, {}
    for chain in chains:
        job = chain.runs[0]
        if chain.chain_id in known or job.sampler not in CHAINED_SAMPLERS:
            continue
        if not manifest.transition(job.transition).warm_start:
            continue
        done = _recorded_chain(chain, recorded.get(chain.chain_id), every, manifest.seed)
        if done is not None:  # ran warm here before: the same chain, whatever its source's fate
            starts[chain.chain_id] = done
            continue
        source = _recorded_source(recorded.get(chain.chain_id), every, root) or \
            _latest_state(by_key.get(_job_key(chain), {}), root)
        if source is None:
            continue
        table = root / ("runs.parquet" if source["run_id"] in rows else "retired.parquet")
        start, why = _compatible(chain, source, manifest.rig, table)
        if start is None:
            cold[chain.chain_id] = why
        else:
            starts[chain.chain_id] = start
    return starts, cold


def _recorded_chain(chain: Chain, run_id: str | None, every: dict[str, dict], seed: int
                    ) -> WarmStart | None:
    """The warm start recorded for ``chain`` when the warm chain's first step finished here
    (its source may be pruned since: the chain needs no state any more)."""
    if not run_id:
        return None
    first = with_warm_start(chain, run_id, seed).runs[0].run_id
    if every.get(first, {}).get("status") not in COMPLETED:
        return None
    return WarmStart(chain.chain_id, run_id, "", -1, "", chain.runs[0].sampler, 0, ())


def _recorded_source(run_id: str | None, every: dict[str, dict], root: Path) -> dict | None:
    row = every.get(run_id) if run_id else None
    return row if row is not None and _has_state(row, root) else None


def _has_state(row: dict, root: Path) -> bool:
    return (row.get("status") in COMPLETED and bool(row.get("checkpoint_path"))
            and (root / str(row["checkpoint_path"])).is_file())


def _latest_state(chains_of_key: dict[str, list[dict]], root: Path) -> dict | None:
    """The last finished step with a state of the earlier chain: the current rows' chain if
    there is one, else the retired chain added last."""
    if not chains_of_key:
        return None
    best = min(chains_of_key, key=lambda k: (k.split(":")[0],
                                             -max(int(r["run_order"]) for r in chains_of_key[k])))
    steps = [r for r in chains_of_key[best] if _has_state(r, root)]
    return max(steps, key=lambda r: int(r["step"])) if steps else None


def _compatible(chain: Chain, source: dict, rig: str, table: Path
                ) -> tuple[WarmStart | None, str]:
    """The warm start of ``chain`` from ``source`` (a row of ``table``), or why it is cold."""
    old = identity(spec_dict(spec_from_json(str(source["spec_json"]))))
    new = identity(spec_dict(chain.runs[0].spec))
    if old["rig"] != rig:
        raise StoreError(f"{table}: run {source['run_id']} is a run of rig "
                         f"{old['rig']!r}, this library's rig is {rig!r}: a warm start needs a "
                         "run of the same rig (the file was edited by hand?)")
    problem = [f for f in PROBLEM_FIELDS if old[f] != new[f]]
    if problem:
        return None, f"{', '.join(problem)} changed since run {source['run_id']}: a new problem"
    changes = tuple(c for f in GOAL_FIELDS for c in _changes(f, old[f], new[f]))
    if not changes:
        return None, f"the goals equal run {source['run_id']}'s (only budgets or settings " \
                     "changed)"
    return WarmStart(chain.chain_id, str(source["run_id"]), str(source["chain_id"]),
                     int(source["step"]), str(source["checkpoint_path"]), str(source["sampler"]),
                     int(source["dim"]), changes, _digest(source)), ""


def _digest(row: dict) -> tuple[int, int] | None:
    size, crc = row.get("checkpoint_bytes"), row.get("checkpoint_crc32")
    return None if size is None or crc is None else (int(size), int(crc))


def _changes(name: str, old, new) -> list[str]:
    if isinstance(old, dict):
        keys = sorted(set(old) | set(new))
        return [f"{name}.{k} {_fmt(old.get(k, 'inf'))} -> {_fmt(new.get(k, 'inf'))}"
                for k in keys if old.get(k, "inf") != new.get(k, "inf")]
    return [] if old == new else [f"{name} {_fmt(old)} -> {_fmt(new)}"]


def _fmt(v) -> str:
    if isinstance(v, (list, tuple)):
        return "(" + ", ".join(_fmt(x) for x in v) + ")"
    return f"{v:g}" if isinstance(v, float) else str(v)


def load_states(root: Path, starts: dict[str, WarmStart], chains: list[Chain],
                finished: set[str]) -> dict[str, dict]:
    """Warm chains' step-0 run id -> the source's sampler state (plain arrays), for the warm
    chains (``starts``: by their new chain id) whose step 0 has not finished. Raises
    StoreError (nothing written) when a state is missing, unreadable, or of another sampler or
    dimension D than its run."""
    from pipeline.store import READ_ERRORS, file_digest, load_arrays

    out = {}
    for chain in chains:
        job, start = chain.runs[0], starts.get(chain.chain_id)
        if start is None or job.run_id in finished:
            continue
        path = root / start.checkpoint
        try:
            if start.digest is not None and file_digest(path) != start.digest:
                raise ValueError("its size or CRC-32 differs from what the run wrote")
            arrays = load_arrays(path)
            name, dim = str(arrays["name"][()]), int(arrays["dim"][()])
        except READ_ERRORS as exc:
            raise StoreError(f"{path}: the sampler state run {start.source_run_id} ended with "
                             f"cannot be read ({type(exc).__name__}: {exc}); a warm start of "
                             f"{job.transition} needs it (set warm_start = false to start "
                             "cold)") from None
        if name != job.sampler or dim != start.dim:
            raise StoreError(f"{path}: a state of sampler {name!r} with D = {dim}, but the warm "
                             f"start of {job.transition} needs one of {job.sampler!r} with "
                             f"D = {start.dim}, as run {start.source_run_id} recorded: the file "
                             "does not belong to that run (edited by hand?)")
        out[job.run_id] = arrays
    return out
