"""``python -m pipeline bench soak``: a graph interrupted at random moments, resumed each time,
ends with the store of an uninterrupted run.

Runs the manifest (default ``manifests/studio-graph.toml`` at ``--scale 0.02``) once without
interruption through ``python -m pipeline run`` (the reference, and its wall time ``T``), then
again into a second directory while interrupting it ``--interruptions`` times (default 5) at
random moments (``--seed``): SIGINT of the driver (Ctrl-C: it cancels its tasks and exits
130), SIGKILL of the driver (its lock and Ray processes left behind) and SIGKILL of a Ray worker
process running a run (Ray re-runs it; the driver goes on; when no run is running yet, the
first one that starts). The kinds take turns in a shuffled
order, each at a moment of the graph's progress: when the soaked store holds a number of
finished runs drawn (``--seed``) without repeats from 1 to N - 1 (N: the reference's runs), so
every planned interruption lands while the graph still has runs to do, however long a resumed
session takes to start Ray. After a driver's interruption the same command is started again and resumes.
An interruption counts as survived when the session after it starts and goes on (a resume that
is refused or fails does not). At the end the two stores are compared without their wall-clock
columns (``pipeline.store.WALL_COLUMNS``). The last line is one JSON object:
``{"interruptions", "survived", "kinds", "completed", "identical", "runs", "reference_s",
"soak_s"}``; the exit code is 0 when every planned interruption was delivered and survived and
the stores are identical.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.commands.scale_args import add_scale_arguments
from pipeline.paths import manifests_dir

KINDS = ("sigint-driver", "sigkill-driver", "sigkill-worker")
WORKER_TITLE = b"ray::execute_run"  # the process title of a worker running a run's task
SIGINT_GRACE_S = 60.0  # s a driver gets to exit after Ctrl-C before it is killed
RESUMED_S = 2.0  # s after an interruption: a session still going then has resumed
WORKER_WAIT_S = 120.0  # s to wait for a worker to kill while a session starts Ray
POLL_S = 0.1  # s between looks at the soaked store's progress


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--manifest", default=str(manifests_dir() / "studio-graph.toml"),
                        help="the graph (default: manifests/studio-graph.toml)")
    add_scale_arguments(parser, scale_default=0.02,
                        scale_help="scale budgets, random samples and repeats (default 0.02)")
    parser.add_argument("--interruptions", type=int, default=5, metavar="N",
                        help="interruptions of the soaked run (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the moments and kinds")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="CPUs of the embedded Ray (default: all cores)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="keep both run directories here (default: a temporary folder)")


def run_command(args: argparse.Namespace, out: Path) -> list[str]:
    """The ``python -m pipeline run`` command of the soak (the same for every session)."""
    cmd = [sys.executable, "-m", "pipeline", "run", str(args.manifest), "--out", str(out),
           "--no-export", "--no-report", "--no-estimate"]
    for flag, value in (("--scale", args.scale), ("--budget-scale", args.budget_scale),
                        ("--repeats", args.repeats), ("--workers", args.workers)):
        if value is not None:
            cmd += [flag, str(value)]
    return cmd


def schedule(n: int, seed: int, runs: int, *, spare: int = 0) -> list[tuple[str, int]]:
    """(kind, finished runs) of each interruption: the kinds in a shuffled round robin, each
    delivered once the store holds that many finished runs, distinct counts in increasing
    order from 1 to ``runs`` - 1 - ``spare`` (as many of the ``spare`` runs kept back as the
    graph allows: with a run per worker still to come, a worker is busy when the count is
    reached; the last run of a tiny graph can end before a worker kill finds it). ValueError
    when the graph has too few runs."""
    if n > runs - 1:
        raise ValueError(f"{n} interruptions need a graph of at least {n + 1} runs, "
                         f"this one has {runs}")
    rng = np.random.default_rng(seed)
    kinds: list[str] = []
    while len(kinds) < n:
        kinds += [KINDS[i] for i in rng.permutation(len(KINDS))]
    last = max(n, runs - 1 - max(spare, 0))
    counts = np.sort(rng.choice(np.arange(1, last + 1), size=n, replace=False))
    return [(k, int(c)) for k, c in zip(kinds[:n], counts)]


def finished_runs(out: Path) -> int:
    """How many runs of the session writing ``out`` have finished: their best-parameter files
    (each run writes one when it ends, before its row reaches runs.parquet)."""
    best = out / "best"
    return sum(1 for f in best.glob("*.npy") if not f.name.startswith(".")) if best.is_dir() else 0


def _wait_for(driver: subprocess.Popen, out: Path, count: int) -> bool:
    """Wait until ``out`` holds ``count`` finished runs; False if the session ended first."""
    while finished_runs(out) < count:
        if driver.poll() is not None:
            return False
        time.sleep(POLL_S)
    return True


def _descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (from /proc)."""
    children: dict[int, list[int]] = {}
    for d in Path("/proc").glob("[0-9]*"):
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(d.name))
    out, todo = [], [pid]
    while todo:
        kids = children.get(todo.pop(), [])
        out += kids
        todo += kids
    return out


def _kill_a_worker(driver: subprocess.Popen, wait_s: float = WORKER_WAIT_S) -> bool:
    """SIGKILL one Ray worker process of ``driver`` that runs a run, waiting up to ``wait_s``
    for one (a resumed session may still be starting Ray); False if none ran by then."""
    deadline = time.monotonic() + wait_s
    while driver.poll() is None and time.monotonic() < deadline:
        for pid in _descendants(driver.pid):
            try:
                if Path(f"/proc/{pid}/cmdline").read_bytes().startswith(WORKER_TITLE):
                    os.kill(pid, signal.SIGKILL)
                    return True
            except OSError:
                continue
        time.sleep(0.5)
    return False


def _interrupt(driver: subprocess.Popen, kind: str) -> bool:
    """Deliver ``kind`` to a running session; True when it was delivered while it ran."""
    if driver.poll() is not None:
        return False
    if kind == "sigkill-worker":
        return _kill_a_worker(driver)
    if kind == "sigint-driver":
        driver.send_signal(signal.SIGINT)
        try:
            driver.wait(SIGINT_GRACE_S)
        except subprocess.TimeoutExpired:
            driver.kill()
    else:
        driver.kill()
    driver.wait()
    return True


def soak(args: argparse.Namespace, out: Path, runs: int, log) -> dict:
    """Run the soaked sessions into ``out`` (their stderr to ``log``) for a graph of ``runs``
    runs; what was delivered and survived, and whether the last session completed the graph."""
    workers = args.workers or os.cpu_count() or 1
    cmd = run_command(args, out)
    plan = schedule(args.interruptions, args.seed, runs, spare=workers)
    survived, kinds = 0, []
    driver = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=log)
    for kind, count in plan:
        if not _wait_for(driver, out, count):
            print(f"  {kind} at {count} of {runs} runs: the session ended first (exit "
                  f"{driver.returncode})", flush=True)
            continue
        if not _interrupt(driver, kind):
            print(f"  {kind} at {count} of {runs} runs: no run to interrupt", flush=True)
            continue
        kinds.append(kind)
        if kind != "sigkill-worker":  # the driver is gone: the same command resumes
            driver = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=log)
        time.sleep(RESUMED_S)
        ok = driver.poll() in (None, 0)  # the session goes on (or has finished the graph)
        survived += int(ok)
        print(f"  {kind} at {count} of {runs} runs: {'resumed' if ok else 'FAILED'}",
              flush=True)
    completed = driver.wait() == 0
    return {"interruptions": len(kinds), "survived": survived, "kinds": kinds,
            "completed": completed}


def same_store(a: Path, b: Path) -> bool:
    """True when the two run directories hold the same runs and curves, wall clocks aside."""
    from pipeline.store import WALL_COLUMNS, load_curves, load_runs

    def frames(root: Path):
        runs, curves = load_runs(root), load_curves(root)
        runs = runs.drop(columns=[c for c in WALL_COLUMNS if c in runs]).reset_index(drop=True)
        curves = curves.drop(columns=["wall_time"]).sort_values(["run_id", "index"])
        return runs, curves.reset_index(drop=True)

    try:
        return all(x.equals(y) for x, y in zip(frames(a), frames(b)))
    except Exception:  # an unreadable store is not the same store
        return False


def run(args: argparse.Namespace) -> int:
    from pipeline.store import load_runs

    folder = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="soak-"))
    try:
        ref, soaked = folder / "reference", folder / "soaked"
        for d in (ref, soaked):
            shutil.rmtree(d, ignore_errors=True)
        folder.mkdir(parents=True, exist_ok=True)
        with open(folder / "sessions.log", "ab") as log:
            print(f"reference: {args.manifest} uninterrupted", flush=True)
            t0 = time.perf_counter()
            done = subprocess.run(run_command(args, ref), stdout=subprocess.DEVNULL,
                                  stderr=log, check=False)
            reference_s = time.perf_counter() - t0
            if done.returncode != 0:
                print(f"error: the reference run exited {done.returncode} (see "
                      f"{folder / 'sessions.log'})", file=sys.stderr)
                return 1
            print(f"reference: {reference_s:.1f} s; {args.interruptions} interruption(s)",
                  flush=True)
            n_runs = len(load_runs(ref))
            if args.interruptions > n_runs - 1:
                print(f"error: {args.interruptions} interruptions need a graph of at least "
                      f"{args.interruptions + 1} runs, {args.manifest} has {n_runs}",
                      file=sys.stderr)
                return 2
            t0 = time.perf_counter()
            counts = soak(args, soaked, n_runs, log)
        result = {**counts, "identical": counts["completed"] and same_store(ref, soaked),
                  "runs": n_runs, "reference_s": round(reference_s, 1),
                  "soak_s": round(time.perf_counter() - t0, 1)}
        print(f"survived {result['survived']} of {result['interruptions']} interruption(s); "
              f"store identical to the uninterrupted run: {result['identical']}")
        print(json.dumps(result))
        good = result["identical"] and result["survived"] == result["interruptions"]
        return 0 if good and result["interruptions"] == args.interruptions else 1
    finally:
        if not args.out:
            shutil.rmtree(folder, ignore_errors=True)
