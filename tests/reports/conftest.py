"""A tiny real run directory (the real pipeline on Ray, in a subprocess) and its report.

Session-scoped: one run of a 2-value sigma.J sweep, sequential vs independent, 2 repeats, 40
samples per run (8 runs), then ``python -m pipeline report`` on it, in a process that must not
import Ray while rendering. About 30-40 s on 2 cores, most of it Ray's start-up.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

TINY_MANIFEST = """
name = "tiny-report"
description = "stand -> crouch, sJ 200 -> 60, sequential vs independent (report tests)"
rig = "humanoid30"
seed = 3

[defaults]
samples = 40
random_samples = 10
batch_size = 20
control_points = 3
sigma = { P = 0.2, R = 0.2, V = 0.4, J = 100.0, D = 1.0 }

[states.stand]
clip = "stand"
at = 1.0

[states.crouch]
clip = "crouch"
at = 0.0

[[transitions]]
from = "stand"
to = "crouch"
footsteps = 1

[[schedules]]
name = "jerk"
vary = "sigma.J"
values = [200, 60]
samplers = ["sequential", "independent"]
repeats = 2
"""

REPORT_NO_RAY = (
    "import sys\n"
    "from pipeline.cli import main\n"
    "rc = main(['report', sys.argv[1], '--quiet'])\n"
    "assert 'ray' not in sys.modules, 'the report imported ray'\n"
    "sys.exit(rc)\n"
)


REPO = Path(__file__).resolve().parents[2]


def _run(cmd: list[str], cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    # the checkout first on the path: an editable install made before reports/ had an
    # __init__.py would otherwise see it as an empty namespace package
    path = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p)
    env = dict(os.environ, PYTHONPATH=path)
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise AssertionError(f"{' '.join(cmd[:4])} failed ({proc.returncode}):\n"
                             f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """A real run directory of the tiny manifest (no report yet)."""
    base = tmp_path_factory.mktemp("report-run")
    manifest = base / "tiny.toml"
    manifest.write_text(TINY_MANIFEST)
    out = base / "run"
    _run([sys.executable, "-m", "pipeline", "run", str(manifest), "--out", str(out),
          "--workers", "2", "--no-report", "--no-export"], base, timeout=600)
    assert (out / "runs.parquet").is_file()
    return out


@pytest.fixture(scope="session")
def report(tiny_run) -> tuple[Path, str, str]:
    """(run_dir, html text, command stdout) after ``python -m pipeline report``."""
    proc = _run([sys.executable, "-c", REPORT_NO_RAY, str(tiny_run)], tiny_run, timeout=600)
    page = tiny_run / "report" / "index.html"
    return tiny_run, page.read_text(encoding="utf-8"), proc.stdout
