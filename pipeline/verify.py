"""Cheap checks of a run directory's files against what ``runs.parquet`` records.

For every run recorded ``ok``: its curve part exists, has the size and CRC-32 written at the
time and as many rows as the run's ``evaluations``; its best vector loads as float64 of shape
(``dim``,); its chain's newest checkpoint (and any older one still kept) has its recorded
size and CRC-32 and holds the sampler's ``dim``. Reading the small files whole and the
checkpoints once is cheap next to any run (a few ms per run). ``verify_runs`` is what a resume
calls before planning (a damaged run is run again, its chain from the last good checkpoint);
``check_run_dir`` adds the directory's own files and is what ``python -m pipeline check``
prints. It checks the runs of ``retired.parquet`` too (runs an earlier manifest of a growing
library named, ``pipeline.runner.incremental``): their files stay on disk until ``run
--prune`` deletes them, and a later manifest may restore them or warm start from them.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from pipeline.atomic import READ_ERRORS, file_digest, is_temp_name
from pipeline.lock import describe_owner, read_owner
from pipeline.motion.run_status import COMPLETED
from pipeline.store import RunStore, read_runs_table, store_files


@dataclass(frozen=True)
class Damage:
    """One damaged file: ``path`` relative to the run directory, what is wrong with it, and
    the run it belongs to ("" for the directory's own files)."""

    path: str
    problem: str
    run_id: str = ""
    retired: bool = False  # a run of retired.parquet (running again does not repair it)


@dataclass
class CheckReport:
    """What ``check_run_dir`` found: runs and files checked, damage, and notes (harmless
    findings such as an unfinished run's leftovers, or a driver writing right now)."""

    run_dir: Path
    runs_checked: int = 0
    files_checked: int = 0
    damaged: list[Damage] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.damaged


def _digest_problem(path: Path, size, crc) -> str | None:
    """None when the file exists and matches the recorded size and CRC-32 (when recorded)."""
    if not path.is_file():
        return "missing"
    if size is None or crc is None:
        return None
    got_size, got_crc = file_digest(path)
    if got_size != size:
        return f"{got_size:,} bytes, {int(size):,} written (truncated or overwritten)"
    if got_crc != crc:
        return "content differs from what was written (CRC-32 mismatch)"
    return None


def _curves_problem(path: Path, row: dict) -> str | None:
    problem = _digest_problem(path, row.get("curves_bytes"), row.get("curves_crc32"))
    if problem:
        return problem
    try:
        rows = pq.ParquetFile(path).metadata.num_rows
    except READ_ERRORS as exc:
        return f"not a readable Parquet file ({type(exc).__name__})"
    if rows != row["evaluations"]:
        return f"{rows} rows, runs.parquet records {row['evaluations']} evaluations"
    return None


def _best_problem(path: Path, row: dict) -> str | None:
    problem = _digest_problem(path, row.get("best_bytes"), row.get("best_crc32"))
    if problem:
        return problem
    try:
        x = np.load(path, allow_pickle=False)
    except READ_ERRORS as exc:
        return f"not a readable .npy file ({type(exc).__name__})"
    if x.dtype != np.float64 or x.shape != (row["dim"],):
        return f"holds {x.dtype} of shape {x.shape}, expected float64 of shape ({row['dim']},)"
    return None


def _checkpoint_problem(path: Path, row: dict) -> str | None:
    problem = _digest_problem(path, row.get("checkpoint_bytes"), row.get("checkpoint_crc32"))
    if problem:
        return problem
    try:
        with np.load(path, allow_pickle=False) as z:
            dim = int(z["dim"][()])
    except READ_ERRORS as exc:
        return f"not a readable sampler checkpoint ({type(exc).__name__})"
    if dim != row["dim"]:
        return f"a sampler of dimension {dim}, the run's is {row['dim']}"
    return None


def _newest_checkpoints(rows: list[dict]) -> set[str]:
    """The checkpoint each chain must still have: its highest ok step's."""
    newest: dict[str, dict] = {}
    for r in rows:
        if r.get("checkpoint_path") and r["step"] >= newest.get(r["chain_id"], {}).get("step", -1):
            newest[r["chain_id"]] = r
    return {r["checkpoint_path"] for r in newest.values()}


def run_files(root: Path, rows: dict[str, dict]):
    """(relative path, check function, row) of every file the completed runs (``ok`` or
    ``no_transition``: both wrote curves, best and checkpoint) must have."""
    ok = [r for r in rows.values() if r.get("status") in COMPLETED]
    must_exist = _newest_checkpoints(ok)
    for r in sorted(ok, key=lambda r: r["run_order"]):
        yield RunStore.curves_rel(r["schedule"], r["sampler"], r["run_id"]), _curves_problem, r
        if r.get("best_path"):
            yield r["best_path"], _best_problem, r
        ckpt = r.get("checkpoint_path")
        if ckpt and (ckpt in must_exist or (root / ckpt).exists()):  # older ones may be gone
            yield ckpt, _checkpoint_problem, r


def verify_runs(root: str | Path, rows: dict[str, dict]) -> list[Damage]:
    """Damaged files of the ``ok`` runs in ``rows`` (run_id -> runs.parquet row)."""
    root = Path(root)
    found: list[Damage] = []
    for rel, check, row in run_files(root, rows):
        problem = check(root / rel, row)
        if problem:
            found.append(Damage(rel, problem, row["run_id"]))
    return found


def _metadata_damage(root: Path) -> list[Damage]:
    found = []
    try:
        fp = json.loads((root / "versions.json").read_text())["fingerprint"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        found.append(Damage("versions.json", _unreadable(root / "versions.json", exc)))
        fp = None
    try:
        resolved = tomllib.loads((root / "manifest.resolved.toml").read_bytes().decode())
        resolved_fp = resolved["pipeline"]["fingerprint"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        found.append(Damage("manifest.resolved.toml",
                            _unreadable(root / "manifest.resolved.toml", exc)))
        resolved_fp = fp
    if fp and resolved_fp != fp:
        found.append(Damage("manifest.resolved.toml", "its fingerprint differs from "
                                                      "versions.json's"))
    return found


def _unreadable(path: Path, exc: BaseException) -> str:
    return "missing" if not path.exists() else f"unreadable ({type(exc).__name__})"


def check_run_dir(run_dir: str | Path) -> CheckReport:
    """Check everything in a run directory that a run or an export wrote (read-only)."""
    root = Path(run_dir)
    report = CheckReport(root)
    owner = read_owner(root)
    if owner is not None:
        report.notes.append(f"a driver is writing this directory now: {describe_owner(owner)}")
    report.damaged += _metadata_damage(root)
    try:
        rows = {r["run_id"]: r for r in read_runs_table(root).to_pylist()}
    except READ_ERRORS as exc:
        report.damaged.append(Damage("runs.parquet", f"unreadable ({type(exc).__name__}): "
                                                     "every run is run again"))
        rows = {}
    if not (root / "runs.parquet").exists() and any((root / "best").glob("*.npy")):
        report.damaged.append(Damage("runs.parquet", "missing, but runs wrote their files: "
                                                     "every run is run again"))
    retired = _retired_rows(root, report)
    report.runs_checked = sum(r.get("status") in COMPLETED
                              for r in (*rows.values(), *retired.values()))
    report.files_checked = sum(1 for _ in run_files(root, rows)) + \
        sum(1 for _ in run_files(root, retired))
    report.damaged += verify_runs(root, rows)
    report.damaged += [Damage(d.path, d.problem, d.run_id, retired=True)
                       for d in verify_runs(root, retired)]
    report.damaged += _export_damage(root, rows)
    _leftovers(root, {**retired, **rows}, report)
    return report


def _retired_rows(root: Path, report: CheckReport) -> dict[str, dict]:
    """retired.parquet's rows (none when there is no such file), and library.json read."""
    from pipeline.runner.incremental import LIBRARY, RETIRED

    if (root / LIBRARY).exists():
        try:
            if not isinstance(json.loads((root / LIBRARY).read_text()), dict):
                raise ValueError("not a JSON object")
        except (OSError, ValueError) as exc:
            report.damaged.append(Damage(LIBRARY, f"unreadable ({type(exc).__name__}): run "
                                                  "with --force to start the library over"))
    if not (root / RETIRED).exists():
        return {}
    try:
        return {r["run_id"]: r for r in pq.read_table(root / RETIRED).to_pylist()}
    except READ_ERRORS as exc:
        report.damaged.append(Damage(RETIRED, f"unreadable ({type(exc).__name__}): run with "
                                              "--force to start the library over"))
        return {}


def _export_damage(root: Path, rows: dict[str, dict]) -> list[Damage]:
    """Exported clips and the report: complete files of their kind (rewritten by `run`)."""
    found = []
    for path in sorted((root / "clips").rglob("*")) if (root / "clips").is_dir() else []:
        problem = _export_problem(path) if path.is_file() and not is_temp_name(path.name) \
            else None
        if problem:
            found.append(Damage(str(path.relative_to(root)), problem))
    page = root / "report" / "index.html"
    if page.is_file() and not page.read_bytes().rstrip().endswith(b"</html>"):
        found.append(Damage("report/index.html", "truncated (no closing </html>)"))
    return found


def _export_problem(path: Path) -> str | None:
    data = path.read_bytes()
    if path.suffix == ".glb":
        ok = len(data) >= 12 and data[:4] == b"glTF" and \
            int.from_bytes(data[8:12], "little") == len(data)
        return None if ok else "not a complete GLB (header length differs from the file's)"
    if path.suffix == ".bvh":
        ok = data.lstrip().startswith(b"HIERARCHY") and b"MOTION" in data
        return None if ok else "not a complete BVH file"
    if path.suffix == ".json":
        try:
            json.loads(data)
        except ValueError:
            return "not valid JSON (truncated?)"
    return None


def _leftovers(root: Path, rows: dict[str, dict], report: CheckReport) -> None:
    temps = [p for p in store_files(root) if is_temp_name(p.name)] if root.is_dir() else []
    if temps:
        report.notes.append(f"{len(temps)} temporary file(s) of unfinished writes (the next "
                            "run removes them)")
    recorded = {RunStore.curves_rel(r["schedule"], r["sampler"], r["run_id"])
                for r in rows.values()}
    parts = [p for p in (root / "curves").rglob("part-*.parquet")] \
        if (root / "curves").is_dir() else []
    extra = [p for p in parts if str(p.relative_to(root)) not in recorded]
    if extra:
        report.notes.append(f"{len(extra)} curve file(s) of runs not recorded yet (an "
                            "interrupted run; the next run writes them again)")
