"""Nodes that come and go mid-graph, on a real multi-node Ray cluster on this machine
(``ray.cluster_utils.Cluster``: nodes on 127.0.0.1, .2 and .3, one CPU each, loopback only,
token authentication as Ray sets it up).

The graph starts on the head and a second node. Once the first run has finished, the second
node is removed (its raylet and workers killed) while it holds a run, and a third node joins:
the driver says so on the progress line (``Progress.event``, ``nodes_lost``, ``runs_rerun``),
Ray runs the lost node's runs again elsewhere, the joined node gets work, and the store equals
the one made in this process without Ray. ``cluster.json`` and the report's run health say a
node was lost and how many runs ran again.
"""

from __future__ import annotations

import shutil
import tempfile

import pandas as pd
import pytest

from pipeline.store import load_runs

pytestmark = pytest.mark.slow  # three Ray nodes on 2 cores: about two minutes

GRAPH = """
name = "node-loss"
seed = 12
[defaults]
samples = 64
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
HEAD, LOST, JOINED = "127.0.0.1", "127.0.0.2", "127.0.0.3"


@pytest.fixture()
def cluster():
    import ray
    from ray.cluster_utils import Cluster

    from pipeline.runner.cluster import _loopback_only

    if ray.is_initialized():
        pytest.skip("a Ray session is already open in this process")
    temp = tempfile.mkdtemp(prefix="rnl", dir="/tmp")  # Ray's socket paths must stay short
    with _loopback_only():
        c = Cluster(initialize_head=True, head_node_args={
            "num_cpus": 1, "node_ip_address": HEAD, "include_dashboard": False,
            "temp_dir": temp})
        try:
            c.add_node(num_cpus=1, node_ip_address=LOST)
            c.wait_for_nodes()
            yield c
        finally:
            c.shutdown()
            shutil.rmtree(temp, ignore_errors=True)


def test_a_node_lost_and_one_joined_mid_graph(cluster, build_run_dir, store_frames, tmp_path):
    from pipeline.manifest import load_manifest
    from pipeline.runner import run_manifest
    from pipeline.runner.cluster import _loopback_only
    from reports.data import load_run_dir
    from reports.health import health_of
    from reports.sections import health_section

    manifest = tmp_path / "graph.toml"
    manifest.write_text(GRAPH)
    reference = build_run_dir(manifest, tmp_path / "reference")
    (lost_node,) = cluster.worker_nodes
    seen = []

    def change_the_cluster(p):
        seen.append(p)
        if p.runs_done >= 1 and not cluster.worker_nodes - {lost_node} and lost_node in \
                cluster.worker_nodes:
            cluster.remove_node(lost_node, allow_graceful=False)
            with _loopback_only():
                cluster.add_node(num_cpus=1, node_ip_address=JOINED)

    out = tmp_path / "run"
    summary = run_manifest(load_manifest(manifest), out, address=cluster.address,
                           progress_fn=change_the_cluster)
    assert (summary.runs_done, summary.runs_failed) == (6, 0), summary.failures
    assert summary.nodes_lost == [LOST] and summary.nodes_joined == [JOINED]
    runs = load_runs(out)
    assert summary.runs_rerun == int((runs["attempt"] > 0).sum()) >= 1
    hosts = {w.rsplit(":", 1)[0] for w in runs["worker"]}
    assert JOINED in hosts, f"the joined node ran nothing: {hosts}"
    events = [p.event for p in seen if p.event]
    assert any(f"node {LOST} lost" in e for e in events), events
    assert any(f"node {JOINED} joined" in e for e in events), events
    assert seen[-1].nodes_lost == 1 and seen[-1].runs_rerun == summary.runs_rerun
    for got, want in zip(store_frames(out), store_frames(reference)):
        pd.testing.assert_frame_equal(got, want)
    health = health_of(load_run_dir(out))
    assert health.nodes_lost == [LOST] and health.runs_rerun == summary.runs_rerun
    html = health_section(health, "", "test")
    assert f"1 node(s) lost while the runs ran: {LOST}" in html
