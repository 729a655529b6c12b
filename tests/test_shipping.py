"""The driver ships what runs read (``pipeline.runner.shipping``, ``pipeline.shipped``): with
the shipment installed, a process that has none of the files (clip, mesh, rig, built-in clips)
runs a job to the same results; without it, the same job fails naming the missing file."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from pipeline import shipped
from pipeline.jobs import expand
from pipeline.manifest import load_manifest
from pipeline.paths import HOME_ENV, examples_dir
from pipeline.runner.shipping import collect
from pipeline.runner.worker import execute_run

MANIFEST = """
name = "shipping"
seed = 5
[defaults]
samples = 8
random_samples = 8
batch_size = 8
control_points = 1
[states.stand]
clip = "stand"
at = 1.0
[states.cmu]
clip = "clips/cmu_walk.bvh"
at = 1.0
[[transitions]]
from = "cmu"
to = "stand"
[[environment.meshes]]
path = "props/crate.obj"
pos = [3.0, 0.0, 0.25]
"""


def forget_loaded_files() -> None:
    """Empty this process's caches of loaded rigs, clips, models and problems."""
    import pipeline.clips
    from pipeline.motion import problem, scene
    from pipeline.rig import load_rig
    from pipeline.runner import worker

    pipeline.clips._CACHE.clear()
    for cached in (problem._core, scene.build_model, load_rig):
        cached.cache_clear()
    worker._PROBLEMS.clear()


@pytest.fixture()
def job(tmp_path):
    import trimesh

    (tmp_path / "clips").mkdir()
    shutil.copy(examples_dir() / "cmu_walk.bvh", tmp_path / "clips")
    (tmp_path / "props").mkdir()
    trimesh.creation.box(extents=(0.5, 0.5, 0.5)).export(tmp_path / "props" / "crate.obj")
    (tmp_path / "m.toml").write_text(MANIFEST)
    (chain,) = expand(load_manifest(tmp_path / "m.toml"))
    yield chain.runs[0]
    shipped.uninstall()
    forget_loaded_files()


def hide_every_file(tmp_path, monkeypatch) -> None:
    """Move the clip and mesh away, point the package at an empty data folder (no rig, no
    built-in clips) and forget what this process loaded."""
    for folder in ("clips", "props"):
        shutil.move(tmp_path / folder, tmp_path / f"gone-{folder}")
    (tmp_path / "empty").mkdir()
    monkeypatch.setenv(HOME_ENV, str(tmp_path / "empty"))
    forget_loaded_files()


def test_the_shipment_holds_the_rig_both_clips_and_the_mesh(job):
    keys = collect([job]).keys()
    assert ("rig", "humanoid30") in keys
    assert {k[1] for k in keys if k[0] == "clip"} == {job.spec.source.clip, "stand"}
    assert [k for k in keys if k[0] == "mesh"] == [("mesh", job.spec.environment.meshes[0].path)]


def test_a_process_without_the_files_runs_the_same_job_from_the_shipment(
        job, tmp_path, monkeypatch):
    want, _ = execute_run(job, None)
    assert want.status in ("ok", "no_transition"), want.reason
    shipment = collect([job])
    hide_every_file(tmp_path, monkeypatch)
    shipped.install(shipment)
    got, _ = execute_run(job, None)
    assert got.status == want.status, got.reason
    for name in ("fitness", "best_so_far"):
        np.testing.assert_array_equal(got.curves[name], want.curves[name])
    np.testing.assert_array_equal(got.best_x, want.best_x)


def test_without_the_shipment_the_run_fails_naming_what_is_missing(job, tmp_path, monkeypatch):
    full = collect([job])
    hide_every_file(tmp_path, monkeypatch)
    out, _ = execute_run(job, None)
    assert out.status == "failed" and "unknown rig 'humanoid30'" in out.reason
    for left_out, named in (("mesh", "crate.obj"), ("clip", "cmu_walk.bvh")):
        shipped.install(shipped.Shipment(f"without the {left_out}", tuple(
            (k, v) for k, v in full.items if k[0] != left_out)))
        forget_loaded_files()
        out, _ = execute_run(job, None)
        assert out.status == "failed" and named in out.reason, out.reason
