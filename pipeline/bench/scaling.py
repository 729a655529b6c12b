"""``python -m pipeline bench scaling``: pipeline evaluations/s with 1 and with 2 Ray workers.

The workload is a small manifest (``manifests/bench-scaling.toml``: 32 independent runs of 64
evaluations). One embedded Ray session with 2 CPUs runs all of it through the real driver and
store, alternately on 1 worker and on 2, ``--rounds`` times: for a 1-worker phase a sleeping
task holds the second CPU slot, so the driver's tasks get exactly one worker. Each 1-worker
phase and the 2-worker phase right after it form a pair; the reported ``ratio`` is the median
of the pairs' throughput ratios. These machines are noisy (one core's speed drifts by +-30%
over minutes), and a pair minutes apart, or the fastest round of each side, would measure the
drift; adjacent phases of one session see nearly the same machine. Throughput counts from the
first submitted run to the last recorded one, after a warm-up task per worker has built the
problem (Ray start-up and the one-off model build are excluded).

``eval_cpu_share`` is the share of worker CPU time spent inside the problem's
``evaluate_batch`` in the 2-worker phases (``eval_cpu_s / cpu_s`` from ``runs.parquet``: process
CPU inside the task, including the sampler and row handling). Targets: ratio >= 1.8, eval CPU
share >= 0.9. ``cpu_util_N`` (worker CPU time / (wall x N)) shows how much of its cores a phase
got, and ``cpu_speed_2`` how much work a worker CPU-second does with both cores busy, relative to
one core alone: ``ratio = 2 x cpu_speed_2 x cpu_util_2 / cpu_util_1`` for every pair, which
separates what the machine loses (``cpu_speed_2 < 1``) from what the pipeline loses (the
utilisation).

What two cores give is also the machine's, not only the pipeline's: two processes stepping
MuJoCo side by side on two vCPUs that share a physical core, or a busy host, run well below
twice one process's speed. So the same runs are executed the same way without Ray, in a pool of
2 plain processes (``execute_run``; one of them idle in the 1-worker phases): ``plain_ratio`` is
the machine's own ceiling for this work and ``ray_efficiency = ratio / plain_ratio`` what the
pipeline keeps of it. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import multiprocessing
import os
import statistics
import tempfile
import time
from pathlib import Path

from pipeline.commands.scale_args import add_scale_arguments, scale_options
from pipeline.paths import manifests_dir

WARM_HOLD_S = 0.5  # a warm-up task holds its worker so the next one lands on another
POLL_S = 0.02


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--manifest", default=str(manifests_dir() / "bench-scaling.toml"),
                        help="the workload (default: manifests/bench-scaling.toml)")
    add_scale_arguments(parser, scale_help="scale the workload's budgets and repeats")
    parser.add_argument("--rounds", type=int, default=3, metavar="N",
                        help="1-worker/2-worker phase pairs per measurement (default 3)")
    parser.add_argument("--no-plain", action="store_true",
                        help="skip the plain-process ceiling (Ray only)")


def _warm(spec) -> int:
    """Build the problem in this worker process and hold the CPU a moment; returns the pid."""
    from pipeline.runner.worker import problem_for

    problem_for(spec)
    time.sleep(WARM_HOLD_S)
    return os.getpid()


def _hold(started: str, release: str) -> None:
    """Occupy one CPU slot of the Ray session, asleep, from ``started`` until ``release``."""
    Path(started).touch()
    while not os.path.exists(release):
        time.sleep(POLL_S)


def _numbers(evaluations: int, wall: float, workers: int, eval_cpu: float, cpu: float
             ) -> dict[str, float]:
    return {"workers": workers, "evaluations": evaluations, "wall_s": wall,
            "evals_per_s": evaluations / wall, "evals_per_cpu_s": evaluations / cpu,
            "eval_cpu_share": eval_cpu / cpu, "cpu_util": cpu / (wall * workers)}


def _ray_phase(chains, workers: int, tmp: Path, k: int) -> dict[str, float]:
    """Run every chain through the driver into a fresh store, on ``workers`` of the 2 slots."""
    import ray

    from pipeline.runner.driver import run_chains
    from pipeline.store import RunStore, load_runs

    store = RunStore(tmp / f"phase-{k}")
    store.prepare("bench", "", {})
    started, release = tmp / f"held-{k}", tmp / f"release-{k}"
    held = None
    if workers == 1:
        held = ray.remote(num_cpus=1)(_hold).remote(str(started), str(release))
        while not started.exists():
            time.sleep(POLL_S)
    try:
        t0 = time.perf_counter()
        summary = run_chains(chains, store, cluster_cpus=workers)
        wall = time.perf_counter() - t0
    finally:
        release.touch()
        if held is not None:
            ray.get(held)
    if summary.runs_failed:
        raise RuntimeError(f"{summary.runs_failed} benchmark run(s) failed: "
                           f"{summary.failures[0][2]}")
    runs = load_runs(store.root)
    return _numbers(summary.evaluations, wall, workers, float(runs["eval_cpu_s"].sum()),
                    float(runs["cpu_s"].sum()))


def measure_ray(chains, rounds: int, report) -> list[dict[str, float]]:
    """Alternating 1-worker and 2-worker phases in one embedded 2-CPU session."""
    import ray

    from pipeline.runner.cluster import ray_session

    phases = []
    with tempfile.TemporaryDirectory(prefix="bench-scaling-") as tmp, ray_session(workers=2):
        warm = ray.remote(num_cpus=1)(_warm)
        ray.get([warm.remote(chains[0].runs[0].spec) for _ in range(4)])
        for k in range(2 * rounds):
            phases.append(_ray_phase(chains, 1 + k % 2, Path(tmp), k))
            report("ray", phases[-1])
    return phases


def measure_plain(chains, rounds: int, report) -> list[dict[str, float]]:
    """The same phases in a pool of 2 plain processes (no Ray, no store): a 1-worker phase
    submits the next run only when the previous one is back."""
    from pipeline.runner.worker import execute_run

    jobs = [run for chain in chains for run in chain.runs]
    if any(job.previous for job in jobs):
        raise ValueError("the plain ceiling needs independent runs (no chained sampler)")
    phases = []
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(2, mp_context=ctx) as pool:
        list(pool.map(_warm, [jobs[0].spec] * 4))
        for k in range(2 * rounds):
            workers = 1 + k % 2
            t0 = time.perf_counter()
            if workers == 1:
                outcomes = [pool.submit(execute_run, job, None).result()[0] for job in jobs]
            else:
                outcomes = [out for out, _ in pool.map(execute_run, jobs, [None] * len(jobs))]
            wall = time.perf_counter() - t0
            failed = [o for o in outcomes if o.status != "ok"]
            if failed:
                raise RuntimeError(f"{len(failed)} benchmark run(s) failed: {failed[0].reason}")
            phases.append(_numbers(sum(o.evaluations for o in outcomes), wall, workers,
                                   sum(o.eval_cpu_s for o in outcomes),
                                   sum(o.cpu_s for o in outcomes)))
            report("plain", phases[-1])
    return phases


def summarize(phases: list[dict[str, float]]) -> dict[str, float]:
    """Medians over the (1-worker, 2-worker) phase pairs.

    A pair's ratio factors exactly into what the machine and what the pipeline lose:
    ``ratio = cpu_speed_2 * 2 * cpu_util_2 / cpu_util_1``, where ``cpu_speed_2`` is how many
    evaluations a worker CPU-second buys with both cores busy relative to one (the machine:
    shared caches, memory, the host's clock) and ``cpu_util_N`` the share of their cores the
    workers got (the pipeline and its tail: Ray's processes, the driver, the last run)."""
    ones, twos = phases[0::2], phases[1::2]
    med = statistics.median

    def paired(key: str) -> float:
        return med(b[key] / a[key] for a, b in zip(ones, twos))

    return {"evals_per_s_1": med(p["evals_per_s"] for p in ones),
            "evals_per_s_2": med(p["evals_per_s"] for p in twos),
            "ratio": paired("evals_per_s"),
            "eval_cpu_share": med(p["eval_cpu_share"] for p in twos),
            "cpu_util_1": med(p["cpu_util"] for p in ones),
            "cpu_util_2": med(p["cpu_util"] for p in twos),
            "cpu_speed_2": paired("evals_per_cpu_s")}


def _print(kind: str, r: dict[str, float]) -> None:
    w = int(r["workers"])
    print(f"{kind} {w} worker{'s' if w > 1 else ''}: {r['evaluations']} evaluations in "
          f"{r['wall_s']:.1f} s = {r['evals_per_s']:.1f} evals/s; "
          f"{100 * r['eval_cpu_share']:.1f}% of worker CPU in evaluate; workers got "
          f"{100 * r['cpu_util']:.0f}% of their cores", flush=True)


def _print_losses(kind: str, s: dict[str, float]) -> None:
    print(f"{kind}: ratio {s['ratio']:.3f} ~ 2 x {s['cpu_speed_2']:.3f} (a CPU-second's work with "
          f"both cores busy, vs one) x {s['cpu_util_2'] / s['cpu_util_1']:.3f} (share of their "
          "cores the 2 workers got, vs 1; medians of the pairs)", flush=True)


def run(args: argparse.Namespace) -> int:
    from pipeline.jobs import expand
    from pipeline.manifest import load_manifest

    chains = expand(load_manifest(args.manifest, **scale_options(args)))
    rounds = max(args.rounds, 1)
    out = summarize(measure_ray(chains, rounds, _print))
    print(f"ratio 2/1 workers (median of {rounds} adjacent pairs): {out['ratio']:.2f} "
          f"(target >= 1.8); eval CPU share (2 workers): {out['eval_cpu_share']:.3f} "
          "(target >= 0.90)")
    _print_losses("ray", out)
    if not args.no_plain:
        plain = summarize(measure_plain(chains, rounds, _print))
        _print_losses("plain", plain)
        out |= {f"plain_{k}": plain[k] for k in ("ratio", "cpu_util_2", "cpu_speed_2")}
        out["ray_efficiency"] = out["ratio"] / out["plain_ratio"]
        print(f"the machine's own ceiling (2/1 plain processes, no Ray): {out['plain_ratio']:.2f};"
              f" the pipeline keeps {100 * out['ray_efficiency']:.0f}% of it")
    print(json.dumps({k: round(v, 4) for k, v in out.items()}))
    return 0
