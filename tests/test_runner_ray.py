"""End to end on an embedded local Ray (2 workers, loopback): store contents, determinism,
resume, interrupt-then-resume, failed runs, the CLI."""

from __future__ import annotations

import shutil

import pandas as pd
import pytest

from pipeline.cli import main
from pipeline.manifest import load_manifest
from pipeline.motion.run_status import COMPLETED
from pipeline.paths import builtin_clips_dir
from pipeline.runner import run_manifest
from pipeline.store import CURVES_SCHEMA, RUNS_SCHEMA, load_curves, load_runs



@pytest.fixture(scope="module")
def ray_embedded():
    from pipeline.runner.cluster import ray_session

    with ray_session(workers=2) as cpus:
        yield cpus


@pytest.fixture(scope="module")
def reference(ray_embedded, tiny_manifest, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "run"
    summary = run_manifest(load_manifest(tiny_manifest), out)
    assert (summary.runs_done, summary.runs_failed, summary.interrupted) == (4, 0, False)
    return out


def test_store_contents(reference):
    runs, curves = load_runs(reference), load_curves(reference)
    assert len(runs) == 4 and set(runs["status"]) <= set(COMPLETED)
    assert len(curves) == 4 * 24
    assert list(runs.columns) == RUNS_SCHEMA.names
    assert list(curves.columns) == CURVES_SCHEMA.names + ["schedule", "sampler"]
    assert set(curves["sampler"]) == {"sequential", "independent"}
    assert all(w.startswith("127.0.0.1:") for w in runs["worker"]), "loopback only"
    assert (runs["cluster_cpus"] == 2).all()
    for rel in runs["best_path"]:
        assert (reference / rel).is_file()
    seq = runs[runs["sampler"] == "sequential"]
    assert list(seq["previous_run_id"]) == ["", seq["run_id"].iloc[0]]
    assert (reference / seq["checkpoint_path"].iloc[1]).is_file()
    assert not (reference / seq["checkpoint_path"].iloc[0]).exists(), "older step pruned"
    for name in ("manifest.resolved.toml", "versions.json"):
        assert (reference / name).is_file()
    assert load_manifest(reference / "manifest.resolved.toml").name == "tiny"


def test_the_embedded_session_listens_on_loopback_only_and_has_no_log_monitor(reference):
    import ipaddress

    import psutil

    procs = psutil.Process().children(recursive=True)  # the GCS, the raylet, its workers ...
    names = [" ".join(p.cmdline()) for p in procs]
    assert any("raylet" in n for n in names) and any("gcs_server" in n for n in names)
    assert not any("log_monitor" in n for n in names), "stopped: nobody reads what it forwards"
    listening = [c.laddr for p in procs for c in p.net_connections(kind="inet")
                 if c.status == psutil.CONN_LISTEN]
    assert listening, "the GCS and the raylet listen somewhere"

    def loopback(ip: str) -> bool:  # gRPC listens on IPv4-mapped IPv6 (::ffff:127.0.0.1)
        addr = ipaddress.ip_address(ip)
        return (getattr(addr, "ipv4_mapped", None) or addr).is_loopback

    assert all(loopback(a.ip) for a in listening), listening


def test_results_do_not_depend_on_workers(reference, in_process_curves, curves_match):
    curves_match(reference, in_process_curves)


def test_rerun_skips_finished_runs(reference, tiny_manifest):
    before = load_runs(reference)
    summary = run_manifest(load_manifest(tiny_manifest), reference)
    assert (summary.runs_skipped, summary.runs_done) == (4, 0)
    pd.testing.assert_frame_equal(load_runs(reference), before)


def test_interrupt_then_resume_gives_the_identical_store(ray_embedded, reference, tiny_manifest,
                                                         store_frames, tmp_path):
    out = tmp_path / "run"
    seen = []

    def stop_after_two(p):
        seen.append(p)
        if p.runs_done >= 2:
            raise KeyboardInterrupt

    first = run_manifest(load_manifest(tiny_manifest), out, progress_fn=stop_after_two)
    assert first.interrupted and 2 <= len(load_runs(out)) < 4
    second = run_manifest(load_manifest(tiny_manifest), out)
    assert not second.interrupted and second.runs_skipped == len(load_runs(out)) - second.runs_done
    want_runs, want_curves = store_frames(reference)
    got_runs, got_curves = store_frames(out)
    pd.testing.assert_frame_equal(got_runs, want_runs)
    pd.testing.assert_frame_equal(got_curves, want_curves)
    assert seen[-1].runs_done == 2 and seen[0].runs_total == 4


FAILING = """
name = "failing"
[defaults]
samples = 16
random_samples = 4
batch_size = 8
control_points = 1
[states.stand]
clip = "stand"
[states.crouch]
clip = "crouch"
[states.broken]
clip = "broken.toml"
[[transitions]]
from = "stand"
to = "crouch"
[[transitions]]
from = "stand"
to = "broken"
"""


def test_failed_run_is_recorded_and_the_others_continue(ray_embedded, tmp_path):
    shutil.copy(builtin_clips_dir() / "crouch.toml", tmp_path / "broken.toml")
    manifest = tmp_path / "m.toml"
    manifest.write_text(FAILING)
    loaded = load_manifest(manifest)  # the clip is valid when the manifest is read ...
    (tmp_path / "broken.toml").write_text("keys = 3\n")  # ... and broken when a worker loads it
    out = tmp_path / "run"
    summary = run_manifest(loaded, out)
    runs = load_runs(out).set_index("transition")
    assert summary.runs_failed == 1 and summary.runs_done == 2
    assert runs.loc["stand-crouch", "status"] in COMPLETED
    assert runs.loc["stand-broken", "status"] == "failed"
    assert "broken.toml" in runs.loc["stand-broken", "reason"]


def test_cli_exits_1_when_a_run_fails(ray_embedded, tmp_path):
    """A mesh obstacle that is valid when the manifest is checked (validation builds the
    scene, so a broken mesh is refused there) and broken by the time the workers load it:
    every run records the failure, and ``run`` exits 1. The mesh breaks as soon as the driver
    takes the run directory's lock, which it does after validation and before starting work."""
    import threading

    import trimesh

    wall = tmp_path / "wall.obj"
    trimesh.creation.box(extents=(0.2, 1.0, 1.0)).export(wall)  # at the origin: a placed wall
    manifest = tmp_path / "m.toml"
    manifest.write_text(FAILING.split("[states.broken]")[0]
                        + '[[transitions]]\nfrom = "stand"\nto = "crouch"\n'
                        + '[[environment.meshes]]\npath = "wall.obj"\npos = [2.0, 0.0, 0.5]\n')
    out = tmp_path / "run"
    done = threading.Event()

    def break_the_mesh_once_locked():
        while not done.is_set() and not (out / ".lock").exists():
            done.wait(0.001)
        wall.write_text("# not a mesh\n")

    breaker = threading.Thread(target=break_the_mesh_once_locked, daemon=True)
    breaker.start()
    try:
        code = main(["run", str(manifest), "--out", str(out), "--no-export", "--no-report"])
    finally:
        done.set()
        breaker.join()
    runs = load_runs(out)
    assert code == 1
    assert list(runs["status"]) == ["failed"] and "wall.obj" in runs["reason"].iloc[0]


class _WorkerKiller:
    """Kills (SIGKILL) the first Ray worker process seen running a run, from a thread."""

    TITLE = "ray::execute_run"  # the task execute_run_task

    def __init__(self):
        import threading

        self.killed: int | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._hunt, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()

    def _hunt(self) -> None:
        """Only this test's own workers (descendants of this process): other Ray sessions on
        the machine, another test run's or a user's, are left alone."""
        import os
        import signal

        import psutil

        me = psutil.Process()
        while not self._stop.is_set() and self.killed is None:
            for proc in me.children(recursive=True):
                try:
                    title = proc.cmdline()[0]
                except (psutil.Error, IndexError):
                    continue
                if title.startswith(self.TITLE):
                    os.kill(proc.pid, signal.SIGKILL)
                    self.killed = proc.pid
                    return
            self._stop.wait(0.005)


def test_a_killed_worker_is_retried_and_the_store_is_unchanged(ray_embedded, reference,
                                                                tiny_manifest, store_frames,
                                                                tmp_path):
    """A worker process dies mid-run (SIGKILL): Ray runs the task again on another worker, and
    because runs are deterministic the store equals the undisturbed one, row for row."""
    out = tmp_path / "run"
    with _WorkerKiller() as killer:
        summary = run_manifest(load_manifest(tiny_manifest), out)
    assert killer.killed is not None, "no worker was seen running a run"
    assert (summary.runs_done, summary.runs_failed) == (4, 0)
    assert f"127.0.0.1:{killer.killed}" not in set(load_runs(out)["worker"])
    for got, want in zip(store_frames(out), store_frames(reference)):
        pd.testing.assert_frame_equal(got, want)


def test_progress_moves_within_a_run(ray_embedded, tiny_manifest_text, tmp_path):
    """One long run: the workers post their evaluation counts after every batch, so snapshots
    taken before the run finishes already count some of its evaluations. (2400 evaluations,
    some seconds: the driver's read of the board answers one tick (0.5 s) late, so a run over
    in two ticks shows no count in flight; 480 evaluations were that on an idle machine, and on
    a loaded one the board actor may start a second or two late.)"""
    manifest = tmp_path / "m.toml"
    manifest.write_text(tiny_manifest_text.replace("samples = 24", "samples = 2400")
                        .replace("values = [200, 20]", "values = [200]")
                        .replace('samplers = ["sequential", "independent"]',
                                 'samplers = ["independent"]'))
    seen = []
    summary = run_manifest(load_manifest(manifest), tmp_path / "run", progress_fn=seen.append)
    assert (summary.runs_done, summary.runs_failed) == (1, 0)
    during = [p.evals_done for p in seen if p.runs_done == 0]
    assert any(0 < n < 2400 for n in during), during
    assert during == sorted(during), "counts only grow"
    assert seen[-1].evals_done == 2400 and seen[-1].runs_done == 1
