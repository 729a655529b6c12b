"""Fixtures for the export tests: a small run directory built in this process (no Ray), the
glTF-Validator, and the project's example clips.

The validator is a Node library in ``tools/gltf-validator``. When it is not installed and ``npm``
is on PATH, the ``validator`` fixture installs it once per session (``npm ci``), so the README's
test command runs the validator tests on a fresh clone. Without node or npm they skip with one
line saying how to enable them; with ``GLTF_VALIDATOR_REQUIRED=1`` (CI) they fail instead."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[2] / "examples" / "clips"

TURN = """[[transitions]]
name = "turn"
from = "stand"
to = "crouch"
heading = 45.0
root_offset = [0.2, 0.1]
"""


@pytest.fixture(scope="session")
def run_manifest_text(exporting_manifest_text) -> str:
    """The shared exporting manifest (tests/conftest.py) plus its transition turned 45 degrees
    and moved (0.2, 0.1) m ("turn")."""
    return exporting_manifest_text + TURN


@pytest.fixture(scope="session")
def run_dir(tmp_path_factory, build_run_dir, run_manifest_text) -> Path:
    """A finished two-transition run directory (stand -> crouch in place, and "turn": the same
    turned 45 degrees and moved (0.2, 0.1) m), not yet exported."""
    root = tmp_path_factory.mktemp("export-run")
    (root / "m.toml").write_text(run_manifest_text)
    return build_run_dir(root / "m.toml", root / "run")


@pytest.fixture(scope="session")
def exported(run_dir):
    """``export_run`` over ``run_dir`` (both formats, 30 Hz)."""
    from pipeline.export import export_run

    calls = []
    summary = export_run(run_dir, progress_fn=lambda *a: calls.append(a))
    return summary, calls


NPM_TIMEOUT_S = 300  # s: a first install fetches under 1 MB; an offline npm gives up sooner


def install_validator() -> str:
    """``npm ci`` in tools/gltf-validator (lockfile versions); '' on success, else why not."""
    from pipeline.export.validate import validator_dir

    return npm_ci(validator_dir())


def npm_ci(folder: Path) -> str:
    """``npm ci`` in ``folder`` (lockfile versions); '' on success, else why not."""
    npm = shutil.which("npm")
    if npm is None:
        return "npm is not on PATH"
    cmd = [npm, "ci", "--prefix", str(folder), "--no-audit", "--no-fund",
           "--prefer-offline", "--loglevel=error"]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=NPM_TIMEOUT_S,
                              check=False)
    except subprocess.TimeoutExpired:
        return f"`npm ci` timed out after {NPM_TIMEOUT_S} s"
    if done.returncode != 0:
        return f"`npm ci` failed: {' '.join(done.stderr.split())[-300:]}"
    return ""


@pytest.fixture(scope="session")
def validator():
    """Validate GLB files with the Khronos glTF-Validator (installed here when npm can);
    returns ``check_gltf``, which gives the reports."""
    from pipeline.export.validate import check_gltf, validator_missing

    reason = validator_missing()
    if reason and shutil.which("node") is not None:
        reason = install_validator() or validator_missing()
    if reason and os.environ.get("GLTF_VALIDATOR_REQUIRED") == "1":
        pytest.fail(f"glTF-Validator required (GLTF_VALIDATOR_REQUIRED=1) but {reason}")
    if reason:
        pytest.skip(f"glTF-Validator tests skipped ({reason}): install Node.js with npm and "
                    "rerun, or run `npm ci --prefix tools/gltf-validator`")
    return check_gltf


@pytest.fixture(scope="session")
def three_loader():
    """Load GLB files with three.js GLTFLoader in Node (tools/three-check, installed here when
    npm can); returns ``load_with_three``. Skips like the validator without Node and npm."""
    from pipeline.export.threecheck import load_with_three, three_dir, three_missing

    reason = three_missing()
    if reason and shutil.which("node") is not None:
        reason = npm_ci(three_dir()) or three_missing()
    if reason and os.environ.get("GLTF_VALIDATOR_REQUIRED") == "1":
        pytest.fail(f"three.js loader check required (GLTF_VALIDATOR_REQUIRED=1) but {reason}")
    if reason:
        pytest.skip(f"three.js loader tests skipped ({reason}): install Node.js with npm and "
                    "rerun, or run `npm ci --prefix tools/three-check`")
    return load_with_three
