"""The tiny manifest on a real local two-core Ray cluster (``ray start --head``), joined with
``run --address``: the curves equal the in-process reference (and so the embedded run's)."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.motion.run_status import COMPLETED
from pipeline.store import load_curves, load_runs

START_TIMEOUT_S = 60


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_port(port: int, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"ray start exited with {proc.returncode}")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            return
        except OSError:
            time.sleep(0.2)
    raise RuntimeError("ray start --head did not open its port in time")


def stop_cluster(proc: subprocess.Popen, temp_dir: str) -> None:
    """Stop exactly this cluster: its process group, then any process of its temp dir."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(2)
            break
        except subprocess.TimeoutExpired:
            continue
    for pid_dir in Path("/proc").glob("[0-9]*"):
        try:
            if temp_dir.encode() in (pid_dir / "cmdline").read_bytes():
                os.kill(int(pid_dir.name), signal.SIGKILL)
        except (OSError, ValueError):
            continue


@pytest.fixture(scope="module")
def cluster():
    import ray

    if ray.is_initialized():
        pytest.skip("a Ray session is already open in this process")
    port = free_port()
    temp_dir = f"/tmp/rpt{port}"
    env = {**os.environ, "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}  # stay on loopback
    proc = subprocess.Popen(  # Ray's CLI on this interpreter (its workers run it too)
        [sys.executable, "-m", "ray.scripts.scripts", "start", "--head", "--block",
         "--num-cpus", "2", "--node-ip-address", "127.0.0.1", "--port", str(port),
         "--include-dashboard=false", "--disable-usage-stats", "--temp-dir", temp_dir],
        env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for_port(port, proc)
        yield f"127.0.0.1:{port}"
    finally:
        stop_cluster(proc, temp_dir)
        shutil.rmtree(temp_dir, ignore_errors=True)


def test_cluster_run_matches_in_process(cluster, tiny_manifest, in_process_curves, curves_match,
                                        tmp_path):
    out = tmp_path / "run"
    assert main(["run", str(tiny_manifest), "--out", str(out), "--address", cluster,
                 "--no-export", "--no-report"]) == 0
    runs = load_runs(out)
    assert len(runs) == 4 and set(runs["status"]) <= set(COMPLETED)
    assert (runs["cluster_cpus"] == 2).all()
    assert len(load_curves(out)) == 96
    curves_match(out, in_process_curves)


def test_ray_address_joins_the_cluster_as_ray_s_tools_do(cluster, tiny_manifest, curves_match,
                                                          in_process_curves, tmp_path,
                                                          monkeypatch, capsys):
    """No --address: RAY_ADDRESS names the cluster (as `ray job submit` sets it for its
    entrypoint); ``--address auto`` finds it the same way."""
    monkeypatch.setenv("RAY_ADDRESS", cluster)
    for args in ([], ["--address", "auto"]):
        out = tmp_path / f"run{len(args)}"
        assert main(["run", str(tiny_manifest), "--out", str(out), "--no-export",
                     "--no-report", "--no-estimate", *args]) == 0
        said = capsys.readouterr().out
        assert f"joined the Ray cluster at {cluster}" in said and "2 CPUs on 1 node(s)" in said
        curves_match(out, in_process_curves)
