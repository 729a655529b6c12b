"""The head of a Ray cluster lost mid-graph: a real cluster (``ray start --head`` on
127.0.0.1, its own temp dir) is stopped, processes and all, once the first run has finished.
``run`` exits 1 with one error line within a bounded time (Ray itself would end the process
after a minute of reconnecting, with no word of what happened), and ``run`` against a new
cluster resumes to the store of the runs made in this process without Ray."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time

import pandas as pd
import pytest


pytestmark = pytest.mark.slow  # two clusters started on 2 cores: about two minutes

GRAPH = """
name = "head-loss"
seed = 13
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
LOST_WITHIN_S = 60  # the bound for the one error line


def start_head(**env_vars: str):
    """A ``ray start --head --block`` cluster of this interpreter on loopback (its processes
    with ``env_vars`` added to the environment): (address, process, temp dir)."""
    from test_runner_cluster import free_port, wait_for_port

    port = free_port()
    temp = f"/tmp/rhl{port}"
    env = {**os.environ, "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", **env_vars}  # loopback
    proc = subprocess.Popen(
        [sys.executable, "-m", "ray.scripts.scripts", "start", "--head", "--block",
         "--num-cpus", "2", "--node-ip-address", "127.0.0.1", "--port", str(port),
         "--include-dashboard=false", "--disable-usage-stats", "--temp-dir", temp],
        env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_for_port(port, proc)
    return f"127.0.0.1:{port}", proc, temp


def stop_head(proc, temp: str) -> None:
    from test_runner_cluster import stop_cluster

    stop_cluster(proc, temp)
    shutil.rmtree(temp, ignore_errors=True)


def run_cli(manifest, out, address) -> subprocess.Popen:
    """``python -m pipeline run`` in its own process, as a user runs it (a process whose Ray
    lost its head is ended by Ray a minute later: the resume is a new process anyway)."""
    return subprocess.Popen(
        [sys.executable, "-m", "pipeline", "run", str(manifest), "--out", str(out),
         "--address", address, "--no-export", "--no-report", "--no-estimate"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def test_head_lost_is_one_error_then_a_new_cluster_resumes_identically(
        build_run_dir, store_frames, tmp_path):
    from pipeline.store import load_runs

    manifest = tmp_path / "graph.toml"
    manifest.write_text(GRAPH)
    reference = build_run_dir(manifest, tmp_path / "reference")
    out = tmp_path / "run"
    address, proc, temp = start_head()
    try:
        driver = run_cli(manifest, out, address)
        while driver.poll() is None and not (
                (out / "runs.parquet").is_file() and len(load_runs(out)) >= 1):
            time.sleep(0.2)
        stop_head(proc, temp)
        killed_at = time.monotonic()
        _, err = driver.communicate(timeout=LOST_WITHIN_S + 30)
        waited = time.monotonic() - killed_at
    finally:
        stop_head(proc, temp)
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert driver.returncode == 1 and len(lines) == 1, err[-2000:]
    assert "lost the Ray cluster: its head" in lines[0] and "run the same command" in lines[0]
    assert waited < LOST_WITHIN_S
    assert 1 <= len(load_runs(out)) < 6  # the finished runs are on disk, not all of them
    address, proc, temp = start_head()
    try:
        resumed = run_cli(manifest, out, address)
        _, err = resumed.communicate(timeout=600)
    finally:
        stop_head(proc, temp)
    assert resumed.returncode == 0, err[-2000:]
    for got, want in zip(store_frames(out), store_frames(reference)):
        pd.testing.assert_frame_equal(got, want)
