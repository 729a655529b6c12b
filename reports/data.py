"""Read a run directory (docs/store.md) into what the report needs: nothing but files.

The report reads ``runs.parquet``, the ``curves/`` dataset (only the columns it plots),
``versions.json``, ``manifest.resolved.toml`` and lists ``clips/<transition>/``; paths inside
the directory are relative, so a run directory copied anywhere renders the same. Rebuilding the
best clips (``reports.transitions``) additionally needs the project's rig and the source clips.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.errors import PipelineError

CURVE_COLUMNS = ("run_id", "transition", "step", "repeat", "index", "best_so_far", "status")


class ReportError(PipelineError, FileNotFoundError):
    """The folder is not a run directory (or holds nothing to report)."""


@dataclass
class RunData:
    """The run directory's contents.

    runs: runs.parquet (one row per run). curves: run_id -> best_so_far (n,) in index order.
    discarded: status -> count of discarded samples. versions: versions.json. manifest_text:
    manifest.resolved.toml. exports: transition -> file names in clips/<transition>/.
    """

    root: Path
    runs: pd.DataFrame
    curves: dict[str, np.ndarray]
    discarded: dict[str, int] = field(default_factory=dict)
    versions: dict = field(default_factory=dict)
    manifest_text: str = ""
    exports: dict[str, list[str]] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return str(self.versions.get("manifest") or self.root.name)

    def manifest_value(self, key: str, default: str = "") -> str:
        """A top-level string value of the resolved manifest (e.g. ``description``)."""
        import tomllib

        try:
            return str(tomllib.loads(self.manifest_text).get(key, default))
        except (tomllib.TOMLDecodeError, ValueError):
            return default


def load_run_dir(run_dir: str | Path) -> RunData:
    """Read ``run_dir``; raises ReportError if it holds no runs.parquet."""
    root = Path(run_dir)
    path = root / "runs.parquet"
    if not path.is_file():
        raise ReportError(f"{root} is not a run directory (no runs.parquet); run "
                          "`python -m pipeline run MANIFEST --out DIR` first")
    runs = pd.read_parquet(path).sort_values("run_order").reset_index(drop=True)
    # curves/ also holds the rows of runs an earlier manifest named (retired.parquet)
    curves, discarded = _read_curves(root, set(runs["run_id"].astype(str)))
    return RunData(root=root, runs=runs, curves=curves, discarded=discarded,
                   versions=_read_json(root / "versions.json"),
                   manifest_text=_read_text(root / "manifest.resolved.toml"),
                   exports=_list_exports(root / "clips"))


def _read_curves(root: Path, run_ids: set[str]
                 ) -> tuple[dict[str, np.ndarray], dict[str, int]]:
    """run_id -> best_so_far in index order, and discarded-sample counts by status, of the
    runs ``run_ids``."""
    folder = root / "curves"
    if not folder.is_dir() or not any(folder.rglob("*.parquet")):
        return {}, {}
    import pyarrow.dataset as ds

    dataset = ds.dataset(folder, format="parquet", partitioning="hive")
    table = dataset.to_table(columns=["run_id", "index", "best_so_far", "status"])
    df = table.to_pandas()
    df = df[df["run_id"].isin(run_ids)].sort_values(["run_id", "index"], kind="stable")
    curves = {str(rid): g["best_so_far"].to_numpy(float) for rid, g in df.groupby("run_id")}
    bad = df.loc[df["status"] != "ok", "status"].value_counts()
    return curves, {str(k): int(v) for k, v in bad.items()}


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def _read_text(path: Path) -> str:
    try:
        return path.read_text()
    except OSError:
        return ""


def _list_exports(folder: Path) -> dict[str, list[str]]:
    if not folder.is_dir():
        return {}
    return {d.name: sorted(f.name for f in d.iterdir() if f.is_file() and
                           not f.name.startswith("."))
            for d in sorted(folder.iterdir()) if d.is_dir()}


def finite(x) -> bool:
    """True for a finite real number (False for None, NaN, inf, strings)."""
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False
