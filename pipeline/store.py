"""The run directory: Parquet layout, atomic writes, readers (schema in docs/store.md).

Only the driver writes here, and every file is written atomically (a temporary file in the same
folder, then ``os.replace``). ``RunStore`` is the writer; ``load_curves`` / ``load_runs`` are the
readers and need nothing but pyarrow and pandas.
"""

from __future__ import annotations

import json
import shutil
import time
import tomllib
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from pipeline.atomic import (  # noqa: F401 - re-exported: the store's write API
    READ_ERRORS, atomic_save_arrays, atomic_save_npy, atomic_write_bytes, atomic_write_table,
    file_digest, is_temp_name, load_arrays,
)
from pipeline.errors import StoreDamagedError, StoreError, machine_error
from pipeline.lock import LOCK_NAME

SCHEMA_VERSION = 1
PARTITION_SCHEMA = pa.schema([("schedule", pa.string()), ("sampler", pa.string())])
CURVES_SCHEMA = pa.schema([
    ("run_id", pa.string()), ("chain_id", pa.string()), ("transition", pa.string()),
    ("step", pa.int32()), ("value", pa.float64()), ("repeat", pa.int32()),
    ("index", pa.int32()), ("fitness", pa.float64()), ("best_so_far", pa.float64()),
    ("kind", pa.string()), ("status", pa.string()), ("wall_time", pa.float64()),
])
_I, _F, _S = pa.int32(), pa.float64(), pa.string()
RUNS_SCHEMA = pa.schema(
    [("run_order", _I), ("run_id", _S), ("chain_id", _S), ("previous_run_id", _S),
     ("transition", _S), ("source", _S), ("target", _S), ("schedule", _S), ("vary", _S),
     ("step", _I), ("n_steps", _I), ("value", _F), ("sampler", _S), ("repeat", _I),
     ("seed", pa.int64()), ("samples", _I), ("random_samples", _I), ("batch_size", _I),
     ("control_points", _I), ("dim", _I)]
    + [(f"sigma_{n}", _F) for n in "PRVJD"]
    + [("root_forward", _F), ("root_left", _F), ("heading", _F), ("source_clip", _S),
       ("source_at", _F), ("target_clip", _S), ("target_at", _F), ("spec_json", _S),
       ("status", _S), ("reason", _S), ("evaluations", _I), ("discarded", _I),
       ("best_fitness", _F)]
    + [(f"best_{p}", _F) for p in ("f_E", "mu_P", "mu_R", "mu_V", "mu_J", "mu_D")]
    + [("best_i_max", _I), ("best_t_max", _F), ("best_index", _I), ("best_path", _S),
       ("checkpoint_path", _S), ("started_at", pa.timestamp("us", tz="UTC")),
       ("finished_at", pa.timestamp("us", tz="UTC")), ("wall_s", _F), ("cpu_s", _F),
       ("eval_cpu_s", _F), ("evals_per_s", _F), ("worker", _S), ("attempt", _I),
       ("cluster_cpus", _I),
       ("package_version", _S), ("mujoco_version", _S), ("ray_version", _S),
       ("warm_from", _S)]
    + [(f"{kind}_{what}", pa.int64()) for kind in ("curves", "best", "checkpoint")
       for what in ("bytes", "crc32")])
# Size and CRC-32 of each of a run's files as written (resume and `check` compare them); they
# differ between identical runs, since the curves hold wall times and .npz members mtimes.
DIGEST_COLUMNS = tuple(f"{kind}_{what}" for kind in ("curves", "best", "checkpoint")
                       for what in ("bytes", "crc32"))
# Columns that differ between otherwise identical runs (excluded when comparing stores).
WALL_COLUMNS = ("started_at", "finished_at", "wall_s", "cpu_s", "eval_cpu_s", "evals_per_s",
                "worker", "attempt", "cluster_cpus", "wall_time") + DIGEST_COLUMNS
RUNS_FLUSH_S = 2.0  # deferred rows reach runs.parquet at most this late (s)

STORE_ENTRIES = ("curves", "state", "best", "clips", "report", "runs.parquet",
                 "manifest.resolved.toml", "versions.json", "retired.parquet", "library.json",
                 "cluster.json")


# ---------------------------------------------------------------------------- writer

class RunStore:
    """Writer for one run directory. Call ``check`` (read-only) then ``prepare`` (writes).

    ``notify`` hears what the store found and did on its own (a damaged runs.parquet, stale
    temporary files removed); the CLI prints it.
    """

    def __init__(self, root: str | Path, *, notify: Callable[[str], None] | None = None):
        self.root = Path(root)
        self.notify = notify
        self._rows: dict[str, dict[str, Any]] = {}
        self._digests: dict[str, tuple[int, int]] = {}  # rel path -> as written this session
        self._ckpt_index: dict[str, dict[str, Any]] | None = None
        self._dirty, self._written_at = False, time.monotonic()

    def _note(self, message: str) -> None:
        if self.notify is not None:
            self.notify(message)

    def existing_fingerprint(self) -> str | None:
        """The fingerprint in versions.json, else in manifest.resolved.toml's [pipeline]."""
        try:
            return json.loads((self.root / "versions.json").read_text())["fingerprint"]
        except (OSError, ValueError, KeyError, TypeError):
            pass
        try:
            text = (self.root / "manifest.resolved.toml").read_bytes().decode()
            return tomllib.loads(text)["pipeline"]["fingerprint"]
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def _holds_only(self, run_ids: set[str] | None) -> bool:
        """runs.parquet is readable and records only (and some of) ``run_ids``: this manifest's
        run, whose versions.json and manifest.resolved.toml were both lost."""
        if not run_ids:
            return False
        try:
            ids = pq.read_table(self.root / "runs.parquet", columns=["run_id"]).column(0)
        except READ_ERRORS:
            return False
        return len(ids) > 0 and set(ids.to_pylist()) <= run_ids

    def check(self, fingerprint: str, *, force: bool = False,
              run_ids: set[str] | None = None, grow: bool = False) -> bool:
        """Raise StoreError if the directory holds another manifest's run (unless ``force``,
        or ``grow``: the caller keeps what is unchanged, ``pipeline.runner.incremental``).

        Returns True when the directory holds this manifest's run (a resume); ``run_ids``
        (the manifest's) recognise it when both metadata files are damaged. Writes nothing.
        """
        if not self.root.exists():
            return False
        if not self.root.is_dir():
            raise StoreError(f"{self.root}: exists and is not a directory")
        if not any(not _ours_to_ignore(p.name) for p in self.root.iterdir()):
            return False
        old = self.existing_fingerprint()
        if old == fingerprint or (old is None and self._holds_only(run_ids)):
            return True
        if force or (grow and old):
            return False
        what = "a run of a different manifest (or settings/--scale/version)" if old else \
            "files that are not a run directory"
        raise StoreError(f"{self.root} holds {what}; choose another --out or pass --force "
                         "to replace it")

    def prepare(self, fingerprint: str, resolved_toml: str, versions: dict[str, Any], *,
                force: bool = False, run_ids: set[str] | None = None,
                grow: bool = False) -> bool:
        """Create or reopen the directory; returns True when resuming this manifest's run.

        ``grow``: a directory of another manifest's run is reopened with its rows (not
        cleared); the caller retires the rows the new manifest does not name."""
        resuming = self.check(fingerprint, force=force, run_ids=run_ids, grow=grow)
        reopen = resuming or (grow and not force and self.existing_fingerprint() is not None)
        if not reopen and self.root.exists():
            self._clear()
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise machine_error(exc, self.root, "create the directory") from None
        if reopen:
            self._rows, self._ckpt_index = self._read_rows(), None
            self._remove_temp_files()
        meta = {"schema": SCHEMA_VERSION, "fingerprint": fingerprint, **versions}
        atomic_write_bytes(self.root / "manifest.resolved.toml", resolved_toml.encode())
        atomic_write_bytes(self.root / "versions.json", json.dumps(meta, indent=2).encode())
        return resuming

    def _read_rows(self) -> dict[str, dict[str, Any]]:
        try:
            table = read_runs_table(self.root)
        except READ_ERRORS as exc:
            self._note(f"{self.root / 'runs.parquet'} is damaged ({_first_line(exc)}): "
                       "every run is run again")
            return {}
        return {r["run_id"]: r for r in table.to_pylist()}

    def _remove_temp_files(self) -> None:
        """Delete the temporary files of writes a killed driver never finished."""
        found = [p for p in store_files(self.root) if is_temp_name(p.name)]
        for p in found:
            p.unlink(missing_ok=True)
        if found:
            self._note(f"removed {len(found)} unfinished temporary file(s) under {self.root}")

    def _clear(self) -> None:
        """Remove this tool's entries only (never unknown files)."""
        try:
            for name in STORE_ENTRIES:
                p = self.root / name
                if p.is_dir():
                    shutil.rmtree(p)
                elif p.exists():
                    p.unlink()
        except OSError as exc:
            raise machine_error(exc, exc.filename or self.root, "remove") from None

    def finished(self) -> dict[str, dict[str, Any]]:
        """run_id -> runs.parquet row of every recorded run (ok or failed)."""
        return dict(self._rows)

    def forget(self, run_ids) -> list[dict[str, Any]]:
        """Drop these runs' rows (written at the next ``flush``): their files are damaged, so
        the next ``plan`` runs them again, or the manifest no longer names them (retired).
        Returns the rows dropped."""
        dropped = [self._rows.pop(r) for r in list(run_ids) if r in self._rows]
        if dropped:
            self._dirty, self._ckpt_index = True, None
        return dropped

    def restore(self, rows) -> None:
        """Put back rows as they were recorded (retired runs a manifest names again): unlike
        ``record_run`` their size and CRC-32 columns are kept (written the session they ran)."""
        for row in rows:
            self._rows[row["run_id"]] = dict(row)
            self._dirty, self._ckpt_index = True, None

    @staticmethod
    def curves_rel(schedule: str, sampler: str, run_id: str) -> str:
        return f"curves/schedule={schedule}/sampler={sampler}/part-{run_id}.parquet"

    def curves_path(self, schedule: str, sampler: str, run_id: str) -> Path:
        return self.root / self.curves_rel(schedule, sampler, run_id)

    def checkpoint_rel(self, chain_id: str, step: int) -> str:
        return f"state/{chain_id}/step-{step}.npz"

    def write_curves(self, schedule: str, sampler: str, run_id: str,
                     columns: dict[str, Any]) -> None:
        """One run's sample rows; ``columns`` maps every CURVES_SCHEMA name to a sequence."""
        table = pa.table({f.name: pa.array(columns[f.name], f.type) for f in CURVES_SCHEMA},
                         schema=CURVES_SCHEMA)
        rel = self.curves_rel(schedule, sampler, run_id)
        self._digests[rel] = atomic_write_table(self.root / rel, table)

    def write_best(self, run_id: str, x: np.ndarray) -> str:
        rel = f"best/{run_id}.npy"
        self._digests[rel] = atomic_save_npy(self.root / rel, np.asarray(x, dtype=np.float64))
        return rel

    def write_checkpoint(self, chain_id: str, step: int, arrays: dict[str, np.ndarray]) -> str:
        rel = self.checkpoint_rel(chain_id, step)
        self._digests[rel] = atomic_save_arrays(self.root / rel, arrays)
        return rel

    def read_checkpoint(self, chain_id: str, step: int) -> dict[str, np.ndarray] | None:
        """The checkpoint's arrays, or None when it is missing, unreadable or not the file its
        run recorded (size and CRC-32): the chain then restarts further back."""
        rel = self.checkpoint_rel(chain_id, step)
        path = self.root / rel
        if not path.is_file():
            return None
        row = self._by_checkpoint().get(rel, {})
        want = (row.get("checkpoint_bytes"), row.get("checkpoint_crc32"))
        try:
            if want[0] is not None and file_digest(path) != want:
                raise ValueError("size or CRC-32 differs from what was written")
            return load_arrays(path)
        except READ_ERRORS as exc:
            self._note(f"{path} is damaged ({_first_line(exc)}): its chain restarts earlier")
            return None

    def _by_checkpoint(self) -> dict[str, dict[str, Any]]:
        """checkpoint_path -> the row that wrote it (built once per change of the rows)."""
        if self._ckpt_index is None:
            self._ckpt_index = {r["checkpoint_path"]: r for r in self._rows.values()
                                if r.get("checkpoint_path")}
        return self._ckpt_index

    def remove_checkpoint(self, chain_id: str, step: int) -> None:
        try:
            (self.root / self.checkpoint_rel(chain_id, step)).unlink(missing_ok=True)
        except OSError as exc:
            raise machine_error(exc, self.root / self.checkpoint_rel(chain_id, step),
                                "remove") from None

    def record_run(self, row: dict[str, Any], *, defer: bool = False) -> None:
        """Add (or replace) one run's row and rewrite runs.parquet sorted by run_order.

        The row gets the size and CRC-32 of the run's files written this session.
        ``defer``: the file is rewritten (whole) only if the last write is RUNS_FLUSH_S old,
        else at the next ``flush``; a run whose row is lost that way (a killed driver) is
        simply run again on resume, with the same result."""
        row = dict(row)
        files = {"curves": self.curves_rel(row["schedule"], row["sampler"], row["run_id"]),
                 "best": row.get("best_path") or "", "checkpoint": row.get("checkpoint_path") or ""}
        for kind, rel in files.items():
            size, crc = self._digests.get(rel, (None, None)) if rel else (None, None)
            row[f"{kind}_bytes"], row[f"{kind}_crc32"] = size, crc
        self._rows[row["run_id"]] = row
        self._dirty, self._ckpt_index = True, None
        if not defer or time.monotonic() - self._written_at >= RUNS_FLUSH_S:
            self.flush()

    def flush(self) -> None:
        """Write runs.parquet if rows were recorded since it was last written."""
        if not self._dirty:
            return
        rows = sorted(self._rows.values(), key=lambda r: r["run_order"])
        atomic_write_table(self.root / "runs.parquet",
                           pa.Table.from_pylist(rows, schema=RUNS_SCHEMA))
        self._dirty, self._written_at = False, time.monotonic()


def _ours_to_ignore(name: str) -> bool:
    """Entries that do not make a directory a run directory: the lock, temporary files."""
    return name == LOCK_NAME or is_temp_name(name)


def store_files(root: Path):
    """Every file under the store's own entries (and its top level)."""
    yield from (p for p in root.iterdir() if p.is_file())
    for name in STORE_ENTRIES:
        if (root / name).is_dir():
            yield from (p for p in (root / name).rglob("*") if p.is_file())


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0][:200]}" if text else type(exc).__name__


# ---------------------------------------------------------------------------- readers

def read_runs_table(root: Path) -> pa.Table:
    path = root / "runs.parquet"
    return pq.read_table(path) if path.is_file() else RUNS_SCHEMA.empty_table()


def _damaged(run_dir: Path, what: str, exc: BaseException) -> StoreDamagedError:
    return StoreDamagedError(f"{run_dir / what}: cannot read it ({_first_line(exc)}); "
                             f"`python -m pipeline check {run_dir}` lists the damaged files, "
                             "and running the manifest again repairs them")


def load_runs(run_dir: str | Path) -> pd.DataFrame:
    """``runs.parquet`` as a DataFrame (one row per recorded run, sorted by run_order).

    Raises StoreDamagedError when the file cannot be read."""
    try:
        return read_runs_table(Path(run_dir)).to_pandas()
    except READ_ERRORS as exc:
        raise _damaged(Path(run_dir), "runs.parquet", exc) from None


def load_curves(run_dir: str | Path, *, run_ids: list[str] | None = None) -> pd.DataFrame:
    """All sample rows of ``curves/`` as a DataFrame with ``schedule`` and ``sampler`` as
    plain string columns, sorted by (transition, schedule, sampler, repeat, step, index).

    Raises StoreDamagedError when a curve file cannot be read."""
    root = Path(run_dir) / "curves"
    schema = pa.unify_schemas([CURVES_SCHEMA, PARTITION_SCHEMA])
    if not root.is_dir():
        table = schema.empty_table()
    else:
        part = ds.partitioning(PARTITION_SCHEMA, flavor="hive")
        flt = ds.field("run_id").isin(run_ids) if run_ids is not None else None
        try:
            dataset = ds.dataset(root, format="parquet", partitioning=part, schema=schema)
            table = dataset.to_table(filter=flt)
        except READ_ERRORS as exc:
            raise _damaged(Path(run_dir), "curves", exc) from None
    keys = ["transition", "schedule", "sampler", "repeat", "step", "index"]
    table = table.sort_by([(k, "ascending") for k in keys])
    return table.to_pandas()
