"""Fault injection on the real pipeline (embedded Ray, real store): a driver SIGKILLed at
several points, damaged files of finished runs, writes the machine refuses, two drivers on one
directory. Every case ends with a store equal to an uninterrupted run's (``comparable``), and
``check`` finds every damaged file planted. The longer kill points run with ``--runslow``."""

from __future__ import annotations

import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from pipeline.cli import main
from pipeline.lock import LOCK_NAME, LockedError, RunDirLock
from pipeline.manifest import load_manifest
from pipeline.runner import run_manifest
from pipeline.store import load_runs
from pipeline.verify import check_run_dir

FAULT_DRIVER = Path(__file__).with_name("fault_driver.py")


@pytest.fixture(scope="module")
def ray_embedded():
    from pipeline.runner.cluster import ray_session

    with ray_session(workers=2) as cpus:
        yield cpus


@pytest.fixture(scope="module")
def reference(ray_embedded, tiny_manifest, tmp_path_factory):
    """The tiny manifest run once without faults (the store every case must end equal to)."""
    out = tmp_path_factory.mktemp("ref") / "run"
    summary = run_manifest(load_manifest(tiny_manifest), out)
    assert (summary.runs_done, summary.runs_failed) == (4, 0)
    return out


def assert_same_store(got: Path, want: Path, store_frames) -> None:
    for a, b in zip(store_frames(got), store_frames(want)):
        pd.testing.assert_frame_equal(a, b)


def error_lines(err: str) -> list[str]:
    assert "Traceback" not in err, err
    return [line for line in err.splitlines() if line.startswith("error:")]


# ------------------------------------------------------------------------- one writer

HOLDER = """
import sys, time
from pipeline.lock import RunDirLock
RunDirLock(sys.argv[1]).acquire()
print("held", flush=True)
time.sleep(120)
"""


def test_a_second_writer_is_refused_and_a_dead_writers_lock_is_taken_over(tmp_path):
    out = tmp_path / "run"
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(LockedError, match=f"another driver: pid {holder.pid} on host"):
            RunDirLock(out).acquire()
    finally:
        os.kill(holder.pid, signal.SIGKILL)
        holder.wait()
    assert (out / LOCK_NAME).exists(), "a killed holder leaves its lock file behind"
    notes = []
    with RunDirLock(out, notify=notes.append):
        assert len(notes) == 1 and f"pid {holder.pid}" in notes[0] and "gone" in notes[0]
    assert not (out / LOCK_NAME).exists(), "released: the lock file is removed"


# ------------------------------------------------------------------------- a killed driver

def _group_members(pgid: int) -> list[int]:
    pids = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                fields = (proc / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid:
                pids.append(int(proc.name))
    return pids


def _kill_leftovers(pgid: int) -> None:
    """SIGKILL what the killed driver started (its Ray processes share its process group)."""
    for pid in _group_members(pgid):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    deadline = time.monotonic() + 10
    while _group_members(pgid) and time.monotonic() < deadline:
        time.sleep(0.05)


def _lock_owner_pid(out: Path) -> int | None:
    import json

    try:
        return json.loads((out / LOCK_NAME).read_text() or "{}").get("pid")
    except (OSError, ValueError):
        return None


KILL_POINTS = [
    "replace:7",  # mid-run: a finished run's file written, not yet renamed
    pytest.param("ray-start", marks=pytest.mark.slow),  # only the lock exists
    pytest.param("replace:3", marks=pytest.mark.slow),  # the first store write of a run
    pytest.param("write:5", marks=pytest.mark.slow),  # half a temporary file on disk
    pytest.param("replace:12", marks=pytest.mark.slow),  # late in the runs
    pytest.param("export", marks=pytest.mark.slow),  # during the export
]


@pytest.mark.parametrize("point", KILL_POINTS)
def test_a_driver_killed_then_resumed_gives_the_uninterrupted_store(
        point, ray_embedded, reference, tiny_manifest, store_frames, tmp_path, capsys):
    """Driver A (a subprocess) runs the manifest; while it holds the directory a second driver
    is refused naming A; A is SIGKILLed at ``point``; resuming gives the reference store, takes
    over A's stale lock and removes A's unfinished temporary file."""
    out = tmp_path / "run"
    log = (tmp_path / "a.log").open("w")
    a = subprocess.Popen([sys.executable, str(FAULT_DRIVER), "run", str(tiny_manifest), "--out",
                          str(out), "--workers", "2", "--no-report"],
                         env={**os.environ, "FAULT_KILL": point}, stdout=log,
                         stderr=subprocess.STDOUT, start_new_session=True)
    try:
        while _lock_owner_pid(out) != a.pid and a.poll() is None:
            time.sleep(0.02)
        assert main(["run", str(tiny_manifest), "--out", str(out)]) == 2
        err = error_lines(capsys.readouterr().err)
        assert len(err) == 1 and f"being written by another driver: pid {a.pid}" in err[0]
        assert a.wait(timeout=600) == -signal.SIGKILL, (tmp_path / "a.log").read_text()
    finally:
        if a.poll() is None:
            a.kill()
        _kill_leftovers(a.pid)
    export = [] if point == "export" else ["--no-export"]  # the export only where it died
    assert main(["run", str(tiny_manifest), "--out", str(out), "--no-report", *export]) == 0
    assert_same_store(out, reference, store_frames)
    resumed = capsys.readouterr().out
    assert f"took over the lock of {out} from pid {a.pid}" in resumed
    if point.startswith(("replace", "write", "export")):
        assert "unfinished temporary file" in resumed
    report = check_run_dir(out)
    assert report.ok and not report.notes, (report.damaged, report.notes)


# ------------------------------------------------------------------------- damaged files

def _truncate(path: Path) -> None:
    with open(path, "r+b") as fh:
        fh.truncate(min(100, path.stat().st_size // 2))


def _flip(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))


DAMAGE = {"truncate": _truncate, "delete": Path.unlink, "flip": _flip}


def _target(run_dir: Path, kind: str) -> Path:
    runs = load_runs(run_dir)
    seq = runs[runs["sampler"] == "sequential"].iloc[-1]
    part = f"curves/schedule=jerk/sampler=independent/part-{runs['run_id'].iloc[-1]}.parquet"
    return run_dir / {"curves": part, "best": runs["best_path"].iloc[0],
                      "checkpoint": seq["checkpoint_path"], "runs": "runs.parquet",
                      "versions": "versions.json", "resolved": "manifest.resolved.toml"}[kind]


@pytest.mark.parametrize("kind, how", [
    (kind, how) for kind in ("curves", "best", "checkpoint", "runs", "versions", "resolved")
    for how in ("truncate", "delete")] + [("curves", "flip"), ("checkpoint", "flip")])
def test_a_damaged_file_is_found_and_repaired(kind, how, ray_embedded, reference, tiny_manifest,
                                              store_frames, tmp_path, capsys):
    out = tmp_path / "run"
    shutil.copytree(reference, out)
    target = _target(out, kind)
    DAMAGE[how](target)
    assert main(["check", str(out)]) == 1
    printed = capsys.readouterr().out
    assert f"damaged: {target}: " in printed, printed
    assert f"repair: python -m pipeline run {tiny_manifest} --out {out}" in printed
    notes = []
    run_manifest(load_manifest(tiny_manifest), out, notify=notes.append)
    if kind in ("curves", "best", "checkpoint"):
        assert any(str(target) in n and "runs again" in n for n in notes), notes
    assert_same_store(out, reference, store_frames)
    assert main(["check", str(out)]) == 0, capsys.readouterr().out


def test_a_damaged_export_is_found_and_rewritten(ray_embedded, tmp_path, capsys,
                                                 exporting_manifest_text):
    manifest = tmp_path / "m.toml"
    manifest.write_text(exporting_manifest_text)
    out = tmp_path / "run"
    assert main(["run", str(manifest), "--out", str(out), "--no-report"]) == 0
    glb = next((out / "clips").rglob("transition.glb"))
    _truncate(glb)
    assert main(["check", str(out)]) == 1
    assert f"damaged: {glb}: not a complete GLB" in capsys.readouterr().out
    assert main(["run", str(manifest), "--out", str(out), "--no-report"]) == 0
    assert main(["check", str(out)]) == 0


# ------------------------------------------------------------------------- refused writes

def _refuse(monkeypatch, root: Path, name: str, code: int, after: int) -> None:
    """Make ``os.<name>`` (``write`` on a descriptor, ``open`` on a path) fail with ``code``
    for files under ``root`` after ``after`` successful calls: the OS refusing the store's
    writes, in this process only."""
    real = getattr(os, name)
    calls = {"n": 0}

    def refused(target, *args, **kwargs):
        path = os.readlink(f"/proc/self/fd/{target}") if name == "write" else os.fspath(target)
        if os.path.abspath(path).startswith(str(root) + os.sep):
            calls["n"] += 1
            if calls["n"] > after:  # as the OS says it (os.open names the file)
                raise OSError(code, os.strerror(code), *([] if name == "write" else [path]))
        return real(target, *args, **kwargs)

    monkeypatch.setattr(os, name, refused)


@pytest.mark.parametrize("name, code, after", [
    ("write", errno.ENOSPC, 4), ("open", errno.EACCES, 3), ("open", errno.EROFS, 0)])
def test_a_refused_write_is_one_error_line_and_the_directory_resumes(
        name, code, after, ray_embedded, reference, tiny_manifest, store_frames, tmp_path,
        capsys, monkeypatch):
    out = tmp_path / "run"
    out.mkdir()
    argv = ["run", str(tiny_manifest), "--out", str(out), "--no-report", "--no-export"]
    with monkeypatch.context() as patch:
        _refuse(patch, out, name, code, after)
        assert main(argv) == 1
    err = error_lines(capsys.readouterr().err)
    assert len(err) == 1 and str(out) in err[0] and os.strerror(code) in err[0], err
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")], "nothing half-written"
    half = [d for d in check_run_dir(out).damaged  # missing rows, not half files
            if d.run_id or not d.problem.startswith("missing")]
    assert not half, half
    assert main(argv) == 0
    assert_same_store(out, reference, store_frames)


def test_a_full_disk_in_the_export_exits_1(ray_embedded, reference, tiny_manifest, tmp_path,
                                           capsys, monkeypatch):
    out = tmp_path / "run"
    shutil.copytree(reference, out)
    with monkeypatch.context() as patch:
        _refuse(patch, out / "clips", "write", errno.ENOSPC, 0)
        assert main(["run", str(tiny_manifest), "--out", str(out), "--no-report"]) == 1
    err = error_lines(capsys.readouterr().err)
    assert len(err) == 1 and "clips" in err[0] and "No space left on device" in err[0], err


@pytest.fixture
def small_tmpfs(tmp_path):
    """A 64 KiB tmpfs (a real full disk), or a skip where mounting is not allowed."""
    mnt = tmp_path / "tmpfs"
    mnt.mkdir()
    mount = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)],
                           capture_output=True, text=True)
    if mount.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mount.stderr.strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_a_real_full_disk_then_more_space_resumes(small_tmpfs, ray_embedded, reference,
                                                  tiny_manifest, store_frames, capsys):
    out = small_tmpfs / "run"
    assert main(["run", str(tiny_manifest), "--out", str(out), "--no-report",
                 "--no-export"]) == 1
    err = error_lines(capsys.readouterr().err)
    assert len(err) == 1 and str(out) in err[0] and "No space left on device" in err[0], err
    half = [d for d in check_run_dir(out).damaged if d.run_id or not d.problem.startswith("missing")]
    assert not half, "what was written is complete"
    subprocess.run(["mount", "-o", "remount,size=16m", str(small_tmpfs)], check=True)
    assert main(["run", str(tiny_manifest), "--out", str(out), "--no-report",
                 "--no-export"]) == 0
    assert_same_store(out, reference, store_frames)
