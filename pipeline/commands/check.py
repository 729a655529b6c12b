"""``python -m pipeline check RUN_DIR``: verify a run directory's files (read-only).

Checks what a resume checks (every finished run's curve part, best vector and newest
checkpoint against the size, CRC-32 and shapes ``runs.parquet`` records) plus the directory's
own files (``versions.json``, ``manifest.resolved.toml``, ``runs.parquet``, a growing
library's ``retired.parquet`` and ``library.json``, whose retired runs' files are checked too:
``run --prune`` deletes a damaged one) and the exported
clips and report, and prints one line per damaged file and what repairs it. Exit codes: 0
nothing damaged; 1 something is damaged (running the manifest again repairs it: the damaged
runs run again, the clips and report are rewritten); 2 not a run directory.
"""

from __future__ import annotations

import argparse
import json
import tomllib
from pathlib import Path

from pipeline.commands.scale_args import scale_flags


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", help="a run directory written by `python -m pipeline run`")


def _origin(root: Path) -> tuple[str, str] | None:
    """(manifest file, its size flags) of the run: manifest.resolved.toml's [pipeline], else
    versions.json (either may be the damaged file)."""
    readers = (lambda: tomllib.loads((root / "manifest.resolved.toml").read_bytes().decode())
               ["pipeline"], lambda: json.loads((root / "versions.json").read_text()))
    for read in readers:
        try:
            meta = read()
            return str(meta["source"]), scale_flags(meta)
        except (OSError, ValueError, KeyError, TypeError):
            continue
    return None


def _repair_command(root: Path) -> str:
    """The `run` command that repairs ``root``."""
    origin = _origin(root)
    if origin is None:
        return f"python -m pipeline run MANIFEST --out {root}"
    source, flags = origin
    return f"python -m pipeline run {source} --out {root}" + flags


def run(args: argparse.Namespace) -> int:
    from pipeline.errors import StoreError
    from pipeline.verify import check_run_dir

    root = Path(args.run_dir)
    if not root.is_dir() or not any((root / n).exists() for n in
                                    ("runs.parquet", "versions.json", "manifest.resolved.toml")):
        raise StoreError(f"{root}: not a run directory (no runs.parquet, versions.json or "
                         "manifest.resolved.toml)")
    report = check_run_dir(root)
    for note in report.notes:
        print(f"note: {note}")
    for d in report.damaged:
        owner = f" (run {d.run_id}: runs again)" if d.run_id and not d.retired else ""
        if d.retired:
            owner = f" (retired run {d.run_id}: `run --prune` deletes it)"
        print(f"damaged: {root / d.path}: {d.problem}{owner}")
    print(f"checked {report.runs_checked} finished run(s), {report.files_checked} run file(s): "
          + ("no damage" if report.ok else f"{len(report.damaged)} damaged file(s)"))
    if not report.ok:
        prune = " --prune" if any(d.retired for d in report.damaged) else ""
        print(f"repair: {_repair_command(root)}{prune}")
    return 0 if report.ok else 1
