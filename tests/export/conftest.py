"""Fixtures for the export tests: a small run directory built in this process (no Ray) and the
project's example clips (the glTF-Validator and three.js fixtures are in tests/conftest.py)."""

from __future__ import annotations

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
