"""The run directory: Parquet layout, atomic writes, readers (DESIGN §10; schema in docs/store.md).

Only the driver writes here, and every file is written atomically (a temporary file in the same
folder, then ``os.replace``). ``RunStore`` is the writer; ``load_curves`` / ``load_runs`` are the
readers and need nothing but pyarrow and pandas.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from pipeline.errors import StoreError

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
       ("eval_cpu_s", _F), ("evals_per_s", _F), ("worker", _S), ("cluster_cpus", _I),
       ("package_version", _S), ("mujoco_version", _S), ("ray_version", _S),
       ("warm_from", _S)])
# Columns that differ between otherwise identical runs (excluded when comparing stores).
WALL_COLUMNS = ("started_at", "finished_at", "wall_s", "cpu_s", "eval_cpu_s", "evals_per_s",
                "worker", "cluster_cpus", "wall_time")
RUNS_FLUSH_S = 2.0  # deferred rows reach runs.parquet at most this late (s)

STORE_ENTRIES = ("curves", "state", "best", "clips", "report", "runs.parquet",
                 "manifest.resolved.toml", "versions.json", "retired.parquet", "library.json")


# ---------------------------------------------------------------------------- atomic writes

def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and ``os.replace``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp makes 0600 files; results are meant to be shared (umask still applies)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_table(path: Path, table: pa.Table) -> None:
    sink = io.BytesIO()
    pq.write_table(table, sink, compression="zstd")
    atomic_write_bytes(path, sink.getvalue())


def atomic_save_arrays(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """``numpy.savez`` of plain arrays (refuses object arrays, so loading needs no pickle)."""
    sink = io.BytesIO()
    for k, v in arrays.items():
        if np.asarray(v).dtype == object:
            raise StoreError(f"checkpoint array {k!r} has dtype object; expected plain arrays")
    np.savez(sink, **{k: np.asarray(v) for k, v in arrays.items()})
    atomic_write_bytes(path, sink.getvalue())


def atomic_save_npy(path: Path, array: np.ndarray) -> None:
    sink = io.BytesIO()
    np.save(sink, np.asarray(array), allow_pickle=False)
    atomic_write_bytes(path, sink.getvalue())


def load_arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


# ---------------------------------------------------------------------------- writer

class RunStore:
    """Writer for one run directory. Call ``check`` (read-only) then ``prepare`` (writes)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self._rows: dict[str, dict[str, Any]] = {}
        self._dirty, self._written_at = False, time.monotonic()

    def existing_fingerprint(self) -> str | None:
        try:
            return json.loads((self.root / "versions.json").read_text())["fingerprint"]
        except (OSError, ValueError, KeyError):
            return None

    def check(self, fingerprint: str, *, force: bool = False, grow: bool = False) -> bool:
        """Raise StoreError if the directory holds another manifest's run (unless ``force``,
        or ``grow``: the caller keeps what is unchanged, ``pipeline.runner.incremental``).

        Returns True when the directory holds this manifest's run (a resume). Writes nothing.
        """
        if not self.root.exists():
            return False
        if not self.root.is_dir():
            raise StoreError(f"{self.root} exists and is not a directory")
        if not any(self.root.iterdir()):
            return False
        old = self.existing_fingerprint()
        if old == fingerprint:
            return True
        if force or (grow and old):
            return False
        what = "a run of a different manifest (or settings/--scale/version)" if old else \
            "files that are not a run directory"
        raise StoreError(f"{self.root} holds {what}; choose another --out or pass --force "
                         "to replace it")

    def prepare(self, fingerprint: str, resolved_toml: str, versions: dict[str, Any], *,
                force: bool = False, grow: bool = False) -> bool:
        """Create or reopen the directory; returns True when resuming this manifest's run.

        ``grow``: a directory of another manifest's run is reopened with its rows (not
        cleared); the caller retires the rows the new manifest does not name."""
        resuming = self.check(fingerprint, force=force, grow=grow)
        reopen = resuming or (grow and not force and self.existing_fingerprint() is not None)
        if not reopen and self.root.exists():
            self._clear()
        self.root.mkdir(parents=True, exist_ok=True)
        if reopen:
            self._rows = {r["run_id"]: r for r in _read_runs_table(self.root).to_pylist()}
        meta = {"schema": SCHEMA_VERSION, "fingerprint": fingerprint, **versions}
        atomic_write_bytes(self.root / "manifest.resolved.toml", resolved_toml.encode())
        atomic_write_bytes(self.root / "versions.json", json.dumps(meta, indent=2).encode())
        return resuming

    def _clear(self) -> None:
        """Remove this tool's entries only (never unknown files)."""
        for name in STORE_ENTRIES:
            p = self.root / name
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()

    def finished(self) -> dict[str, dict[str, Any]]:
        """run_id -> runs.parquet row of every recorded run (ok or failed)."""
        return dict(self._rows)

    def forget(self, run_ids) -> list[dict[str, Any]]:
        """Drop these runs' rows (written at the next ``flush``); returns the rows dropped."""
        dropped = [self._rows.pop(r) for r in list(run_ids) if r in self._rows]
        self._dirty = self._dirty or bool(dropped)
        return dropped

    def curves_path(self, schedule: str, sampler: str, run_id: str) -> Path:
        return self.root / "curves" / f"schedule={schedule}" / f"sampler={sampler}" / \
            f"part-{run_id}.parquet"

    def checkpoint_rel(self, chain_id: str, step: int) -> str:
        return f"state/{chain_id}/step-{step}.npz"

    def write_curves(self, schedule: str, sampler: str, run_id: str,
                     columns: dict[str, Any]) -> None:
        """One run's sample rows; ``columns`` maps every CURVES_SCHEMA name to a sequence."""
        table = pa.table({f.name: pa.array(columns[f.name], f.type) for f in CURVES_SCHEMA},
                         schema=CURVES_SCHEMA)
        atomic_write_table(self.curves_path(schedule, sampler, run_id), table)

    def write_best(self, run_id: str, x: np.ndarray) -> str:
        rel = f"best/{run_id}.npy"
        atomic_save_npy(self.root / rel, np.asarray(x, dtype=np.float64))
        return rel

    def write_checkpoint(self, chain_id: str, step: int, arrays: dict[str, np.ndarray]) -> str:
        rel = self.checkpoint_rel(chain_id, step)
        atomic_save_arrays(self.root / rel, arrays)
        return rel

    def read_checkpoint(self, chain_id: str, step: int) -> dict[str, np.ndarray] | None:
        path = self.root / self.checkpoint_rel(chain_id, step)
        return load_arrays(path) if path.is_file() else None

    def remove_checkpoint(self, chain_id: str, step: int) -> None:
        (self.root / self.checkpoint_rel(chain_id, step)).unlink(missing_ok=True)

    def record_run(self, row: dict[str, Any], *, defer: bool = False) -> None:
        """Add (or replace) one run's row and rewrite runs.parquet sorted by run_order.

        ``defer``: the file is rewritten (whole) only if the last write is RUNS_FLUSH_S old,
        else at the next ``flush``; a run whose row is lost that way (a killed driver) is
        simply run again on resume, with the same result."""
        self._rows[row["run_id"]] = row
        self._dirty = True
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


# ---------------------------------------------------------------------------- readers

def _read_runs_table(root: Path) -> pa.Table:
    path = root / "runs.parquet"
    return pq.read_table(path) if path.is_file() else RUNS_SCHEMA.empty_table()


def load_runs(run_dir: str | Path) -> pd.DataFrame:
    """``runs.parquet`` as a DataFrame (one row per recorded run, sorted by run_order)."""
    return _read_runs_table(Path(run_dir)).to_pandas()


def load_curves(run_dir: str | Path, *, run_ids: list[str] | None = None) -> pd.DataFrame:
    """All sample rows of ``curves/`` as a DataFrame with ``schedule`` and ``sampler`` as
    plain string columns, sorted by (transition, schedule, sampler, repeat, step, index)."""
    root = Path(run_dir) / "curves"
    schema = pa.unify_schemas([CURVES_SCHEMA, PARTITION_SCHEMA])
    if not root.is_dir():
        table = schema.empty_table()
    else:
        part = ds.partitioning(PARTITION_SCHEMA, flavor="hive")
        dataset = ds.dataset(root, format="parquet", partitioning=part, schema=schema)
        flt = ds.field("run_id").isin(run_ids) if run_ids is not None else None
        table = dataset.to_table(filter=flt)
    keys = ["transition", "schedule", "sampler", "repeat", "step", "index"]
    table = table.sort_by([(k, "ascending") for k in keys])
    return table.to_pandas()
