"""The run directory: schema, atomic writes, refusal of another manifest's run, readers."""

from __future__ import annotations

import json
import os

import duckdb
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from pipeline.errors import StoreError
from pipeline.store import (
    CURVES_SCHEMA, RUNS_SCHEMA, WALL_COLUMNS, RunStore, atomic_write_bytes, load_curves,
    load_runs,
)


def curve_columns(run_id: str, n: int = 3) -> dict:
    return {"run_id": [run_id] * n, "chain_id": ["c"] * n, "transition": ["a-b"] * n,
            "step": [0] * n, "value": [1.0] * n, "repeat": [0] * n, "index": list(range(n)),
            "fitness": [0.1 * i for i in range(n)], "best_so_far": [0.1 * i for i in range(n)],
            "kind": ["initial"] + ["random"] * (n - 1), "status": ["ok"] * n,
            "wall_time": [0.01 * i for i in range(n)]}


def run_row(order: int, run_id: str) -> dict:
    row = {f.name: None for f in RUNS_SCHEMA}
    row.update(run_order=order, run_id=run_id, status="ok", reason="", best_fitness=0.5)
    return row


def test_prepare_writes_metadata_and_reopens(tmp_path):
    store = RunStore(tmp_path / "r")
    assert store.prepare("fp1", "name = 'x'\n", {"package": "0"}) is False
    meta = json.loads((tmp_path / "r" / "versions.json").read_text())
    assert meta["fingerprint"] == "fp1" and meta["schema"] == 1
    store.record_run(run_row(1, "b"))
    store.record_run(run_row(0, "a"))
    again = RunStore(tmp_path / "r")
    assert again.prepare("fp1", "name = 'x'\n", {}) is True
    assert set(again.finished()) == {"a", "b"}
    assert list(load_runs(tmp_path / "r")["run_id"]) == ["a", "b"], "sorted by run_order"


def test_deferred_rows_reach_the_file_on_flush(tmp_path):
    store = RunStore(tmp_path / "r")
    store.prepare("fp1", "", {})
    store.record_run(run_row(0, "a"))
    store.record_run(run_row(1, "b"), defer=True)
    assert list(load_runs(tmp_path / "r")["run_id"]) == ["a"]
    assert set(store.finished()) == {"a", "b"}
    store.flush()
    assert list(load_runs(tmp_path / "r")["run_id"]) == ["a", "b"]


def test_other_manifest_refused_unless_force(tmp_path):
    RunStore(tmp_path / "r").prepare("fp1", "", {})
    (tmp_path / "r" / "notes.txt").write_text("mine")
    with pytest.raises(StoreError, match="different manifest"):
        RunStore(tmp_path / "r").check("fp2")
    store = RunStore(tmp_path / "r")
    store.write_best("x", np.zeros(3))
    assert store.prepare("fp2", "", {}, force=True) is False
    assert not (tmp_path / "r" / "best").exists()
    assert (tmp_path / "r" / "notes.txt").read_text() == "mine", "unknown files are kept"


def test_foreign_directory_refused(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "thesis.pdf").write_text("x")
    with pytest.raises(StoreError, match="not a run directory"):
        RunStore(tmp_path / "d").check("fp")


def test_curves_read_with_pyarrow_pandas_duckdb(tmp_path):
    store = RunStore(tmp_path)
    store.prepare("fp", "", {})
    store.write_curves("jerk", "sequential", "r1", curve_columns("r1"))
    store.write_curves("jerk", "independent", "r2", curve_columns("r2", 4))
    df = load_curves(tmp_path)
    assert len(df) == 7 and set(df["sampler"]) == {"sequential", "independent"}
    assert list(df.columns) == [f.name for f in CURVES_SCHEMA] + ["schedule", "sampler"]
    assert len(pd.read_parquet(tmp_path / "curves")) == 7
    n = duckdb.sql(f"SELECT count(*) FROM read_parquet('{tmp_path}/curves/**/*.parquet', "
                   "hive_partitioning=true) WHERE schedule = 'jerk'").fetchall()[0][0]
    assert n == 7
    part = store.curves_path("jerk", "sequential", "r1")
    assert pq.read_schema(part).names == [f.name for f in CURVES_SCHEMA]
    assert len(load_curves(tmp_path, run_ids=["r2"])) == 4


def test_empty_store_reads_as_empty_frames(tmp_path):
    assert load_curves(tmp_path).empty and load_runs(tmp_path).empty
    assert "best_fitness" in load_runs(tmp_path).columns
    assert set(WALL_COLUMNS) - {"wall_time"} <= set(RUNS_SCHEMA.names)


def test_atomic_write_leaves_no_partial_file(tmp_path, monkeypatch):
    target = tmp_path / "x.bin"
    atomic_write_bytes(target, b"old")

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.bin"], "temp file removed"


def test_checkpoints_are_plain_arrays(tmp_path):
    store = RunStore(tmp_path)
    arrays = {"X": np.arange(6.0).reshape(2, 3), "name": np.array("sequential")}
    rel = store.write_checkpoint("chain", 0, arrays)
    back = store.read_checkpoint("chain", 0)
    assert rel == "state/chain/step-0.npz" and np.array_equal(back["X"], arrays["X"])
    assert store.read_checkpoint("chain", 1) is None
    with pytest.raises(StoreError, match="object"):
        store.write_checkpoint("chain", 1, {"bad": np.array([{}], dtype=object)})


def test_a_checkpoint_that_differs_from_what_was_written_is_not_resumed_from(tmp_path):
    notes = []
    store = RunStore(tmp_path / "r", notify=notes.append)
    store.prepare("fp", "", {})
    rel = store.write_checkpoint("chain", 0, {"dim": np.array(3), "X": np.arange(3.0)})
    store.record_run({**run_row(0, "a"), "schedule": "s", "sampler": "sequential",
                      "checkpoint_path": rel})
    again = RunStore(tmp_path / "r", notify=notes.append)
    assert again.prepare("fp", "", {}) is True
    assert again.read_checkpoint("chain", 0)["X"].tolist() == [0.0, 1.0, 2.0]
    path = tmp_path / "r" / rel
    data = bytearray(path.read_bytes())
    data[-30] ^= 0xFF  # inside the zip's directory: the size is unchanged
    path.write_bytes(bytes(data))
    assert again.read_checkpoint("chain", 0) is None
    assert len(notes) == 1 and "CRC-32" in notes[0] and "restarts earlier" in notes[0]


def test_forget_returns_the_rows_and_restore_keeps_their_digests(tmp_path):
    """A retired run's row goes out with its size and CRC-32 columns and comes back with them
    (``record_run`` would fill them from this session's writes: none for an old run)."""
    store = RunStore(tmp_path / "r")
    store.prepare("fp1", "", {})
    store.write_best("a", np.zeros(3))
    store.record_run({**run_row(0, "a"), "best_path": "best/a.npy", "schedule": "single",
                      "sampler": "cma"})
    row = store.finished()["a"]
    assert row["best_bytes"] == (tmp_path / "r" / "best" / "a.npy").stat().st_size
    assert store.forget(["a", "missing"]) == [row] and store.finished() == {}
    store.flush()
    assert load_runs(tmp_path / "r").empty
    later = RunStore(tmp_path / "r")  # another session: nothing written by it
    later.prepare("fp2", "", {}, grow=True)
    later.restore([row])
    later.flush()
    (back,) = pq.read_table(tmp_path / "r" / "runs.parquet").to_pylist()
    assert (back["best_bytes"], back["best_crc32"]) == (row["best_bytes"], row["best_crc32"])
    assert back["best_crc32"] is not None
