"""A tiny graph on a real 2-node Ray cluster on this machine (``ray.cluster_utils.Cluster``: a
head node on 127.0.0.1 and a second node on 127.0.0.2, one CPU each, loopback only), joined
with ``--address`` as a real cluster would be: both nodes run tasks, and the store equals the
one the embedded session writes (the results do not depend on where the runs ran)."""

from __future__ import annotations

import shutil
import tempfile

import pandas as pd
import pytest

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
            cluster.add_node(num_cpus=1, node_ip_address=NODES[1])
            cluster.wait_for_nodes()
            yield cluster.address
        finally:
            cluster.shutdown()
            shutil.rmtree(temp, ignore_errors=True)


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
