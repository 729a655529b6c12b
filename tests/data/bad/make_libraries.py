"""Writes the run directories of the corpus's library cases (args/library-*/): directories an
earlier manifest ran in, each refused by `run` with one error and left as it was.
`python tests/data/bad/make_libraries.py` (then `UPDATE_GOLDEN=1 python -m pytest
tests/test_bad_inputs.py` if a message changed).

- library-other-rig: a library of rig humanoid29; args/ok.toml is of humanoid30.
- library-hand-edited: its runs.parquet is not a Parquet file.
- library-warm-other-d: args/warm.toml re-tunes stand -> crouch (sigma_J 200 -> 65), whose
  earlier run's recorded state (state/<chain>/step-0.npz) is of D = 34, the run's is 68.
- library-warm-other-rig: the earlier run's recorded spec is of rig humanoid31.
"""
import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.jobs import expand
from pipeline.manifest import load_manifest
from pipeline.runner.records import job_row
from pipeline.store import RUNS_SCHEMA

ARGS = Path(__file__).resolve().parent / "args"
FP = "0123456789abcdef" * 4  # an earlier manifest's fingerprint


def _library(name: str, rig: str, rows: list[dict]) -> Path:
    root = ARGS / name
    shutil.rmtree(root, ignore_errors=True)
    root.mkdir()
    (root / "versions.json").write_text(json.dumps({"schema": 1, "fingerprint": FP}) + "\n")
    (root / "manifest.resolved.toml").write_text(
        f'name = "earlier"\nrig = "{rig}"\n\n[pipeline]\nfingerprint = "{FP}"\n')
    pq.write_table(pa.Table.from_pylist(rows, schema=RUNS_SCHEMA), root / "runs.parquet")
    return root


def _earlier_run(root: Path, *, state_dim: int, spec_rig: str) -> None:
    """One finished run of warm.toml's transition at sigma_J = 200 and its sampler state."""
    text = (ARGS / "warm.toml").read_text().replace("J = 65", "J = 200")
    tmp = root / "earlier.toml"
    tmp.write_text(text)
    job = expand(load_manifest(tmp))[0].runs[0]
    tmp.unlink()
    ckpt = f"state/{job.chain_id}/step-0.npz"
    row = {**job_row(job), "status": "ok", "reason": "", "evaluations": 24,
           "checkpoint_path": ckpt}
    row["spec_json"] = row["spec_json"].replace('"humanoid30"', f'"{spec_rig}"')
    pq.write_table(pa.Table.from_pylist([row], schema=RUNS_SCHEMA), root / "runs.parquet")
    (root / ckpt).parent.mkdir(parents=True)
    np.savez(root / ckpt, name=np.array("sequential"), dim=np.array(state_dim))


if __name__ == "__main__":
    _library("library-other-rig", "humanoid29", [])
    (_library("library-hand-edited", "humanoid30", []) / "runs.parquet").write_bytes(
        b"run_order,run_id\n0,abc\n")
    _earlier_run(_library("library-warm-other-d", "humanoid30", []), state_dim=34,
                 spec_rig="humanoid30")
    _earlier_run(_library("library-warm-other-rig", "humanoid30", []), state_dim=68,
                 spec_rig="humanoid31")
