"""Shared pytest options (``--runslow`` runs the tests marked ``@pytest.mark.slow``) and
fixtures.

The glTF-Validator and the three.js loader check are Node libraries in ``tools/``. When one is
not installed and ``npm`` is on PATH, its fixture (``validator``, ``three_loader``) installs it
once per session (``npm ci``), so the README's test command runs those tests on a fresh clone.
Without node or npm they skip with one line saying how to enable them; with
``GLTF_VALIDATOR_REQUIRED=1`` (CI) they fail instead."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from pipeline.motion.run_status import COMPLETED


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--runslow", action="store_true", default=False,
                     help="also run tests marked @pytest.mark.slow (long end-to-end cases)")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--runslow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def stand_crouch():
    """The quickstart's stand -> crouch problem, built once per test session."""
    from pipeline.motion import ClipState, TransitionSpec, build_problem

    return build_problem(TransitionSpec(source=ClipState("stand", 1.0),
                                        target=ClipState("crouch", 0.0)))


# ------------------------------------------------------------------ pipeline end-to-end helpers
# The tiny manifest tests the pipeline's mechanics: 24 samples find nothing better than a hard
# cut on this transition, so its runs end ``no_transition`` (pipeline.motion.run_status), which
# stores curves, best vectors and sampler states exactly like ``ok``.
TINY_MANIFEST = """
name = "tiny"
seed = 1
[defaults]
samples = 24
random_samples = 8
batch_size = 8
control_points = 2
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[[transitions]]
from = "stand"
to = "crouch"
footsteps = 1
[[schedules]]
name = "jerk"
vary = "sigma.J"
values = [200, 20]
samplers = ["sequential", "independent"]
"""
CURVE_KEYS = ["run_id", "index", "fitness", "best_so_far", "kind", "status"]

# K = 5 and stand -> crouch (at 0.5 s): the initial guess (evaluated first in every run) beats
# the hard cut by far, so its runs end ok with 12 samples and have a clip to export (the tiny
# manifest's end no_transition, which export leaves without one; pipeline.motion.run_status)
EXPORTING_MANIFEST = """
name = "export-test"
seed = 3
[defaults]
samples = 12
random_samples = 4
batch_size = 6
control_points = 5
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
at = 0.5
[[transitions]]
from = "stand"
to = "crouch"
"""


@pytest.fixture(scope="session")
def exporting_manifest_text() -> str:
    """A one-transition manifest whose 12-sample runs end ok, with a clip to export."""
    return EXPORTING_MANIFEST


@pytest.fixture(scope="session")
def build_run_dir():
    """``build_run_dir(manifest_path, out)`` -> out: every job of the manifest run in this
    process (chains carrying their sampler state, no Ray) and stored as the Ray driver does."""
    return run_in_process


@pytest.fixture(scope="session")
def tiny_manifest_text() -> str:
    """The text of the tiny manifest, for tests that edit it before writing it."""
    return TINY_MANIFEST


@pytest.fixture(scope="session")
def tiny_manifest(tmp_path_factory: pytest.TempPathFactory):
    """A 4-run, 96-evaluation stand -> crouch manifest (K = 2) on the real problem."""
    path = tmp_path_factory.mktemp("tiny") / "tiny.toml"
    path.write_text(TINY_MANIFEST)
    return path


@pytest.fixture(scope="session")
def in_process_curves(tiny_manifest):
    """The tiny manifest's curves computed in this process without Ray (the reference)."""
    import pandas as pd

    from pipeline.jobs import expand
    from pipeline.manifest import load_manifest
    from pipeline.runner.worker import execute_run

    frames = []
    for chain in expand(load_manifest(tiny_manifest)):
        state = None
        for job in chain.runs:
            out, state = execute_run(job, state)
            assert out.status in COMPLETED, out.reason
            frames.append(pd.DataFrame({"run_id": job.run_id, **{
                k: out.curves[k] for k in CURVE_KEYS[1:]}}))
    return pd.concat(frames).astype({"index": "int32", "kind": str, "status": str})


@pytest.fixture(scope="session")
def store_frames():
    """``store_frames(run_dir)`` -> (runs, curves) without wall-clock columns (see below)."""
    return comparable


@pytest.fixture(scope="session")
def curves_match():
    """``curves_match(run_dir, reference)`` asserts a store's curves equal the reference's."""
    return assert_curves_match


def comparable(run_dir):
    """(runs, curves) of a run directory without wall-clock columns, in a canonical order."""
    from pipeline.store import WALL_COLUMNS, load_curves, load_runs

    runs = load_runs(run_dir)
    curves = load_curves(run_dir)
    runs = runs.drop(columns=[c for c in WALL_COLUMNS if c in runs]).reset_index(drop=True)
    curves = curves.drop(columns=["wall_time"]).sort_values(["run_id", "index"])
    return runs, curves.reset_index(drop=True)


def assert_curves_match(run_dir, reference) -> None:
    import pandas as pd

    _, curves = comparable(run_dir)
    got = curves[CURVE_KEYS].astype({"kind": str, "status": str})
    want = reference.sort_values(["run_id", "index"]).reset_index(drop=True)[CURVE_KEYS]
    pd.testing.assert_frame_equal(got.reset_index(drop=True), want, check_dtype=False)


def run_in_process(manifest_path, out):
    """See the ``build_run_dir`` fixture."""
    import pipeline
    from pipeline.jobs import expand
    from pipeline.manifest import fingerprint, load_manifest
    from pipeline.runner import resolved_text, versions
    from pipeline.runner.records import curve_columns, run_row
    from pipeline.runner.worker import execute_run
    from pipeline.store import RunStore

    manifest = load_manifest(manifest_path)
    fp = fingerprint(manifest, pipeline.__version__)
    store = RunStore(out)
    store.prepare(fp, resolved_text(manifest, fp), {"manifest": manifest.name, **versions()})
    for chain in expand(manifest):
        state = None
        for job in chain.runs:
            result, state = execute_run(job, state)
            assert result.status in COMPLETED, result.reason
            store.write_curves(job.schedule, job.sampler, job.run_id, curve_columns(job, result))
            best = store.write_best(job.run_id, result.best_x)
            store.record_run(run_row(job, result, best_path=best, checkpoint_path="",
                                     cluster_cpus=1))
    store.flush()
    return out


# ------------------------------------------------------------------ Node tools
NPM_TIMEOUT_S = 300  # s: a first install fetches under 1 MB; an offline npm gives up sooner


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


def _node_tool(what: str, missing, folder: Path) -> None:
    """Install a Node tool of ``tools/`` when it is missing and node is here (``npm ci``);
    fail (``GLTF_VALIDATOR_REQUIRED=1``) or skip, saying why, when it still cannot run."""
    reason = missing()
    if reason and shutil.which("node") is not None:
        reason = npm_ci(folder) or missing()
    if reason and os.environ.get("GLTF_VALIDATOR_REQUIRED") == "1":
        pytest.fail(f"{what} required (GLTF_VALIDATOR_REQUIRED=1) but {reason}")
    if reason:
        pytest.skip(f"{what} tests skipped ({reason}): install Node.js with npm and rerun, or "
                    f"run `npm ci --prefix tools/{folder.name}`")


@pytest.fixture(scope="session")
def validator():
    """Validate GLB files with the Khronos glTF-Validator (installed here when npm can);
    returns ``check_gltf``, which gives the reports."""
    from pipeline.export.validate import check_gltf, validator_dir, validator_missing

    _node_tool("glTF-Validator", validator_missing, validator_dir())
    return check_gltf


@pytest.fixture(scope="session")
def three_loader():
    """Load GLB files with three.js GLTFLoader in Node (tools/three-check, installed here when
    npm can); returns ``load_with_three``. Skips like the validator without Node and npm."""
    from pipeline.export.threecheck import load_with_three, three_dir, three_missing

    _node_tool("three.js loader check", three_missing, three_dir())
    return load_with_three
