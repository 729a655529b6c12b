"""A tiny graph on a real 2-node Ray cluster on this machine (``ray.cluster_utils.Cluster``: a
head node on 127.0.0.1 and a second node on 127.0.0.2, one CPU each, loopback only), joined
with ``--address`` as a real cluster would be: both nodes run tasks, and the store equals the
one the embedded session writes (the results do not depend on where the runs ran).

The second node is a bare one: its working directory is an empty folder and its package finds
no rig and no built-in clip (``TRANSITION_PIPELINE_HOME`` names an empty folder for its
processes), and a manifest's clip and mesh files are moved away once the driver has loaded
them: the driver ships what the runs read (``pipeline.shipped``), so no node needs a file.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile

import pandas as pd
import pytest

from pathlib import Path

from pipeline.cli import main
from pipeline.store import load_runs

GRAPH = """
name = "two-node"
seed = 9
[defaults]
samples = 24
random_samples = 8
batch_size = 8
control_points = 1
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[states.walk]
clip = "walk"
at = 0.8
[[transitions]]
pairs = "all"
"""
NODES = ("127.0.0.1", "127.0.0.2")  # two loopback addresses: two nodes one can tell apart


@pytest.fixture(scope="module")
def manifest(tmp_path_factory):
    path = tmp_path_factory.mktemp("two-node") / "graph.toml"
    path.write_text(GRAPH)
    return path


@pytest.fixture(scope="module")
def embedded(manifest, tmp_path_factory):
    import ray

    if ray.is_initialized():
        pytest.skip("a Ray session is already open in this process")
    out = tmp_path_factory.mktemp("embedded") / "run"
    assert main(["run", str(manifest), "--out", str(out), "--workers", "2",
                 "--no-export", "--no-report"]) == 0
    return out


@pytest.fixture(scope="module")
def two_nodes(embedded):
    from ray.cluster_utils import Cluster

    from pipeline.runner.cluster import _loopback_only

    temp = tempfile.mkdtemp(prefix="rmn", dir="/tmp")  # Ray's socket paths must stay short
    with _loopback_only():
        cluster = Cluster(initialize_head=True, head_node_args={
            "num_cpus": 1, "node_ip_address": NODES[0], "include_dashboard": False,
            "temp_dir": temp})
        try:
            with bare_environment(temp):
                cluster.add_node(num_cpus=1, node_ip_address=NODES[1])
            cluster.wait_for_nodes()
            yield cluster.address
        finally:
            cluster.shutdown()
            shutil.rmtree(temp, ignore_errors=True)


@contextlib.contextmanager
def bare_environment(temp: str):
    """Processes started in the block (a node's raylet, and so its workers) run in an empty
    folder with a package that finds no data folder of its own."""
    from pipeline.paths import HOME_ENV

    bare = Path(temp) / "bare"
    bare.mkdir()
    old_env, old_cwd = os.environ.get(HOME_ENV), os.getcwd()
    os.environ[HOME_ENV] = str(bare)
    os.chdir(bare)
    try:
        yield
    finally:
        os.chdir(old_cwd)
        if old_env is None:
            os.environ.pop(HOME_ENV)
        else:
            os.environ[HOME_ENV] = old_env


def test_both_nodes_run_tasks_and_the_store_equals_the_embedded_run(
        manifest, embedded, two_nodes, store_frames, tmp_path):
    out = tmp_path / "run"
    assert main(["run", str(manifest), "--out", str(out), "--address", two_nodes,
                 "--no-export", "--no-report"]) == 0
    runs = load_runs(out)
    assert len(runs) == 6 and set(runs["status"]) <= {"ok", "no_transition"}  # all completed
    assert (runs["cluster_cpus"] == 2).all()
    hosts = {w.rsplit(":", 1)[0] for w in runs["worker"]}
    assert hosts == set(NODES), f"runs ran on {hosts}"
    for got, want in zip(store_frames(out), store_frames(embedded)):
        pd.testing.assert_frame_equal(got, want)


def test_the_second_node_has_no_data_and_an_empty_working_directory(two_nodes):
    import ray
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    from pipeline.runner.cluster import ray_session

    @ray.remote(num_cpus=1)
    def look():
        from pipeline.paths import builtin_clips_dir, rigs_dir

        return (ray.util.get_node_ip_address(), os.listdir("."), rigs_dir().is_dir(),
                builtin_clips_dir().is_dir())

    with ray_session(two_nodes):
        (node,) = [n["NodeID"] for n in ray.nodes()
                   if n["Alive"] and n["NodeManagerAddress"] == NODES[1]]
        where = NodeAffinitySchedulingStrategy(node, soft=False)
        assert ray.get(look.options(scheduling_strategy=where).remote()) == (
            NODES[1], [], False, False)


FILES = """
name = "files"
seed = 4
[defaults]
samples = 16
random_samples = 8
batch_size = 8
control_points = 1
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[states.cmu]
clip = "clips/cmu_walk.bvh"
at = 1.0
[[transitions]]
pairs = "all"
[[environment.meshes]]
path = "props/crate.obj"
pos = [3.0, 0.0, 0.25]
"""


def test_no_node_needs_a_file_the_driver_ships_clips_meshes_and_the_rig(
        two_nodes, build_run_dir, store_frames, tmp_path):
    """Clip and mesh files disappear after the driver has loaded them (at its first progress
    report, before any run is submitted): every run still completes, on both nodes, with the
    results of the runs made in this process while the files were there."""
    import trimesh

    from pipeline.manifest import load_manifest
    from pipeline.paths import examples_dir
    from pipeline.runner import run_manifest

    (tmp_path / "clips").mkdir()
    shutil.copy(examples_dir() / "cmu_walk.bvh", tmp_path / "clips")
    (tmp_path / "props").mkdir()
    trimesh.creation.box(extents=(0.5, 0.5, 0.5)).export(tmp_path / "props" / "crate.obj")
    manifest = tmp_path / "files.toml"
    manifest.write_text(FILES)
    reference = build_run_dir(manifest, tmp_path / "reference")
    moved = []

    def move_the_files_away(_snapshot):
        if not moved:
            for folder in ("clips", "props"):
                moved.append(shutil.move(tmp_path / folder, tmp_path / f"gone-{folder}"))

    out = tmp_path / "run"
    summary = run_manifest(load_manifest(manifest), out, address=two_nodes,
                           progress_fn=move_the_files_away)
    assert moved and not (tmp_path / "clips").exists()
    assert (summary.runs_done, summary.runs_failed) == (6, 0), summary.failures
    hosts = {w.rsplit(":", 1)[0] for w in load_runs(out)["worker"]}
    assert hosts == set(NODES), f"runs ran on {hosts}"
    for got, want in zip(store_frames(out), store_frames(reference)):
        pd.testing.assert_frame_equal(got, want)
