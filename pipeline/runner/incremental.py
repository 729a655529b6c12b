"""Incremental manifests: a changed manifest re-run into the run directory it ran in
(docs/store.md).

A run directory is a library that grows with its manifest. Re-running a changed manifest into
it keeps every finished run whose run id the new manifest still has (same transition, spec,
budget, sampler, seed and chain: ``pipeline.jobs``) and runs only what is new or changed; a
changed transition may start warm (``pipeline.runner.warmstart``). ``plan_library`` decides
(read-only, before Ray starts: every error leaves the directory as it was), ``apply_library``
writes the decision, ``prune_library`` removes what is retired. Files:

- ``runs.parquet``: the rows of the current manifest's runs only: what report and export show.
- ``retired.parquet`` (same schema): rows of runs an earlier manifest named and the current one
  does not. Their curves, best vectors and checkpoints stay where they are, so a later manifest
  that names them again gets them back without running them, and a changed transition can warm
  start from them; ``run --prune`` deletes them (and the clip folders of transitions gone).
- ``library.json``: ``generations`` (one per manifest fingerprint run here: ``order_base``,
  ``order_end``) and ``warm_starts`` (cold chain id -> source run id), so a resume repeats
  every decision.

``run_order`` of a kept row never changes (its row stays byte-identical). New runs are numbered
after every run the directory has seen: a generation's runs get ``order_base + position in its
expansion``; the runs of a chain the directory already knows continue that chain's numbers.
A directory of another rig is refused: a different rig is a different library.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from pipeline.atomic import READ_ERRORS
from pipeline.errors import StoreError
from pipeline.jobs import Chain, with_warm_start
from pipeline.manifest.model import Manifest
from pipeline.motion.run_status import COMPLETED
from pipeline.runner import warmstart
from pipeline.runner.warmstart import WarmStart

RETIRED = "retired.parquet"
LIBRARY = "library.json"
_FORCE_HINT = "choose another --out, or pass --force to discard the directory"


@dataclass(frozen=True)
class Library:
    """A run directory as found: ``fingerprint`` (versions.json; None: no run yet), ``rig``
    (manifest.resolved.toml), ``rows`` (runs.parquet) and ``retired`` (retired.parquet) by run
    id, and library.json's ``generations`` and ``warm_starts``."""

    root: Path
    fingerprint: str | None = None
    rig: str | None = None
    rows: dict[str, dict] = field(default_factory=dict)
    retired: dict[str, dict] = field(default_factory=dict)
    generations: tuple[dict, ...] = ()
    warm_starts: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Delta:
    """What a run of a manifest into a directory does. chains: the manifest's chains as they
    run (warm ones re-keyed, run orders set). Run ids: kept (finished, not run again; restored
    = those that come back from retired.parquet), resumed (known to the directory, unfinished
    or failed), changed (new runs of transitions the directory held), added (runs of new
    transitions), retired (current rows the manifest no longer names). warm: new chain id ->
    its warm start; cold: cold chain id -> why a chain with an earlier run starts cold."""

    chains: tuple[Chain, ...]
    kept: tuple[str, ...] = ()
    restored: tuple[str, ...] = ()
    resumed: tuple[str, ...] = ()
    changed: tuple[str, ...] = ()
    added: tuple[str, ...] = ()
    retired: tuple[str, ...] = ()
    warm: dict[str, WarmStart] = field(default_factory=dict)
    cold: dict[str, str] = field(default_factory=dict)
    generation: dict = field(default_factory=dict)
    previous: Library | None = None

    @property
    def grows(self) -> bool:
        """True when the directory held another manifest's run."""
        p = self.previous
        return p is not None and p.fingerprint not in (None, self.generation.get("fingerprint"))

    def transitions(self, run_ids) -> list[str]:
        """The transitions of these run ids, in manifest order."""
        ids = set(run_ids)
        return list(dict.fromkeys(r.transition for c in self.chains for r in c.runs
                                  if r.run_id in ids))


# ---------------------------------------------------------------------------- reading

def read_library(root: str | Path, fingerprint: str | None = None) -> Library:
    """The directory's library files; StoreError (naming the file) when one is unreadable.

    On a resume (the directory's fingerprint is ``fingerprint``, or unknown) a damaged
    runs.parquet or manifest.resolved.toml is no refusal: the store notes it and verified
    resume runs the damaged runs again (``pipeline.verify``)."""
    import pyarrow.parquet as pq

    from pipeline.store import RunStore

    root = Path(root)
    fp = RunStore(root).existing_fingerprint()
    resume = fp is None or fp == fingerprint
    if fp is None and not (root / "runs.parquet").is_file():
        return Library(root)
    mpath = root / "manifest.resolved.toml"
    try:
        rig = str(tomllib.loads(mpath.read_text())["rig"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        if not resume:
            raise StoreError(f"{mpath}: cannot tell this library's rig ({type(exc).__name__}: "
                             f"{exc}); was it edited by hand? {_FORCE_HINT}") from None
        rig = None
    tables = {}
    for name in ("runs.parquet", RETIRED):
        path = root / name
        try:
            rows = pq.read_table(path).to_pylist() if path.is_file() else []
            tables[name] = {str(r["run_id"]): r for r in rows}
        except READ_ERRORS as exc:
            if resume and name == "runs.parquet":
                tables[name] = {}
                continue
            raise StoreError(f"{path}: not a readable runs table ({type(exc).__name__}); was "
                             f"it edited by hand? {_FORCE_HINT}") from None
    lib = _json(root / LIBRARY, dict) if (root / LIBRARY).is_file() else {}
    return Library(root, fp, rig, tables["runs.parquet"], tables[RETIRED],
                   tuple(lib.get("generations", ())), dict(lib.get("warm_starts", {})))


def _json(path: Path, kind: type):
    try:
        value = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise StoreError(f"{path}: not readable JSON ({exc}); was it edited by hand? "
                         f"{_FORCE_HINT}") from None
    if not isinstance(value, kind):
        raise StoreError(f"{path}: expected a JSON object; was it edited by hand? {_FORCE_HINT}")
    return value


# ---------------------------------------------------------------------------- deciding

def plan_library(root: str | Path, manifest: Manifest, chains: list[Chain], fingerprint: str,
                 *, force: bool = False) -> Delta:
    """What running ``chains`` (``jobs.expand(manifest)``) into ``root`` keeps, runs and
    retires. Reads only; raises StoreError for another rig or an unreadable library file."""
    lib = Library(Path(root)) if force else read_library(root, fingerprint)
    if lib.rig is not None and lib.rig != manifest.rig:
        raise StoreError(f"{lib.root}: a library of rig {lib.rig!r}; this manifest's rig is "
                         f"{manifest.rig!r}: a different rig is a different library "
                         f"({_FORCE_HINT})")
    starts, cold = warmstart.choose(chains, manifest, lib.rows, lib.retired, lib.warm_starts,
                                    lib.root)
    warm, chains = {}, list(chains)
    for i, chain in enumerate(chains):
        start = starts.get(chain.chain_id)
        if start is not None:
            chains[i] = with_warm_start(chain, start.source_run_id, manifest.seed)
            warm[chains[i].chain_id] = start
    generation = _generation(lib, manifest, fingerprint, sum(len(c.runs) for c in chains))
    chains = _numbered(chains, {**lib.retired, **lib.rows}, generation["order_base"])
    return _classify(lib, tuple(chains), warm, cold, generation)


def _generation(lib: Library, manifest: Manifest, fingerprint: str, n_runs: int) -> dict:
    """This fingerprint's generation: its own if it ran here before, else numbered after
    everything the directory has seen (0 in a new directory or one written before libraries)."""
    for g in lib.generations:
        if g.get("fingerprint") == fingerprint:
            return dict(g)
    seen = [int(r["run_order"]) + 1 for r in (*lib.rows.values(), *lib.retired.values())]
    seen += [int(g.get("order_end", 0)) for g in lib.generations]
    base = 0 if lib.fingerprint in (None, fingerprint) else max(seen, default=0)
    return {"fingerprint": fingerprint, "manifest": manifest.name, "order_base": base,
            "order_end": base + n_runs}


def _numbered(chains: list[Chain], known: dict[str, dict], base: int) -> list[Chain]:
    """Chains with every run's ``order`` set (see the module docstring)."""
    first = {}
    for r in known.values():
        first.setdefault(r["chain_id"], int(r["run_order"]) - int(r["step"]))
    out = []
    for chain in chains:
        origin = first.get(chain.chain_id, base + chain.runs[0].order)
        runs = tuple(dataclasses.replace(j, order=origin + j.step) for j in chain.runs)
        out.append(Chain(chain.chain_id, runs, chain.chained))
    return out


def _classify(lib: Library, chains: tuple[Chain, ...], warm: dict, cold: dict,
              generation: dict) -> Delta:
    known = {**lib.retired, **lib.rows}
    done = {rid for rid, r in known.items() if r.get("status") in COMPLETED}
    seen_chains = {r["chain_id"] for r in known.values()}
    seen_transitions = {r["transition"] for r in known.values()}
    kept, resumed, changed, added = [], [], [], []
    for chain in chains:
        for job in chain.runs:
            if job.run_id in done:
                kept.append(job.run_id)
            elif job.run_id in known or chain.chain_id in seen_chains:
                resumed.append(job.run_id)
            elif job.transition in seen_transitions:
                changed.append(job.run_id)
            else:
                added.append(job.run_id)
    named = {j.run_id for c in chains for j in c.runs}
    return Delta(chains, tuple(kept),
                 tuple(r for r in kept if r in lib.retired and r not in lib.rows),
                 tuple(resumed), tuple(changed), tuple(added),
                 tuple(r for r in lib.rows if r not in named), warm, cold, generation, lib)


def load_warm_states(root: str | Path, delta: Delta, *,
                     finished: set[str] | None = None) -> dict[str, dict]:
    """The states the warm chains' unfinished first steps start from (``plan.plan``);
    ``finished``: the run ids that need none (default: the kept ones)."""
    done = set(delta.kept) if finished is None else finished
    return warmstart.load_states(Path(root), delta.warm, list(delta.chains), done)


# ---------------------------------------------------------------------------- writing

def apply_library(store, delta: Delta) -> None:
    """Move the retired rows out of runs.parquet and the restored ones back, and record the
    generation and warm starts (library.json). ``store``: the prepared ``RunStore``."""
    from pipeline.store import atomic_write_bytes

    lib = delta.previous or Library(store.root)
    retired = {**lib.retired, **{r["run_id"]: r for r in store.forget(delta.retired)}}
    restored = [retired[r] for r in delta.restored]
    # retired.parquet first: a crash between the writes leaves a row in both files (the
    # runs.parquet copy wins when the directory is read), never in neither
    _write_rows(store.root / RETIRED, retired.values(), keep_empty=bool(lib.retired))
    store.restore(restored)  # as recorded: their size and CRC-32 columns stay
    store.flush()
    if restored:
        _write_rows(store.root / RETIRED, [r for k, r in retired.items()
                                           if k not in delta.restored], keep_empty=True)
    generations = [g for g in lib.generations
                   if g.get("fingerprint") != delta.generation["fingerprint"]]
    warm = {**lib.warm_starts, **{s.cold_chain_id: s.source_run_id for s in delta.warm.values()}}
    data = {"generations": generations + [delta.generation], "warm_starts": warm}
    atomic_write_bytes(store.root / LIBRARY, (json.dumps(data, indent=2) + "\n").encode())


def _write_rows(path: Path, rows, *, keep_empty: bool) -> None:
    import pyarrow as pa

    from pipeline.store import RUNS_SCHEMA, atomic_write_table

    rows = sorted(rows, key=lambda r: int(r["run_order"]))
    if rows or keep_empty:
        atomic_write_table(path, pa.Table.from_pylist(rows, schema=RUNS_SCHEMA))


def prune_library(store, delta: Delta) -> int:
    """Delete every retired run (rows, curves, best vectors, checkpoints of chains no current
    run belongs to) and the clip folders of transitions the manifest no longer has; returns
    the number of runs deleted. The rows go first (a crash leaves orphan files, never rows
    that point at nothing)."""
    from pipeline.store import atomic_write_bytes

    root = store.root
    path = root / RETIRED
    lib = read_library(root, delta.generation.get("fingerprint"))
    gone = list(lib.retired.values())
    if path.is_file():
        _write_rows(path, [], keep_empty=True)
    current = store.finished()
    live_chains = {r["chain_id"] for r in current.values()}
    for r in gone:
        store.curves_path(str(r["schedule"]), str(r["sampler"]), str(r["run_id"])).unlink(
            missing_ok=True)
        if r.get("best_path"):
            (root / str(r["best_path"])).unlink(missing_ok=True)
        if r["chain_id"] not in live_chains:
            shutil.rmtree(root / "state" / str(r["chain_id"]), ignore_errors=True)
    transitions = {r["transition"] for r in current.values()}
    clips = root / "clips"
    for folder in (clips.iterdir() if clips.is_dir() else ()):
        if folder.is_dir() and folder.name not in transitions:
            shutil.rmtree(folder, ignore_errors=True)
    cold_ids = {s.cold_chain_id for s in delta.warm.values()}
    warm = {k: v for k, v in lib.warm_starts.items() if k in cold_ids}
    data = {"generations": list(lib.generations), "warm_starts": warm}
    atomic_write_bytes(root / LIBRARY, (json.dumps(data, indent=2) + "\n").encode())
    return len(gone)
