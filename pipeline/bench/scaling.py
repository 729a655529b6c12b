"""``python -m pipeline bench scaling``: pipeline evaluations/s with 1 and with 2 Ray workers.

Runs the same small manifest (``manifests/bench-scaling.toml``: 32 independent runs of 64
evaluations) in a fresh embedded Ray session with 1 worker, then with 2, and prints each
session's evaluations/s, their ratio, and the share of worker CPU time spent inside the
problem's ``evaluate_batch`` (summed over the runs of the 2-worker session: ``eval_cpu_s /
cpu_s`` from ``runs.parquet``, i.e. process CPU inside the task, including the sampler and row
handling). Throughput is measured from the first submitted run to the last recorded one, after
a warm-up task per worker has built the problem (Ray start-up and the one-off model build are
excluded). Targets: ratio >= 1.8, eval CPU share >= 0.9.

What two cores give is the machine's, not the pipeline's: on a virtual machine whose two vCPUs
share a physical core, or a busy host, two processes of MuJoCo stepping each run well below
twice one process's speed. So the same runs are also executed without Ray, by 1 and by 2 plain
processes (``execute_run`` in a process pool), and ``plain_ratio`` (the machine's own ceiling
for this work) and ``ray_efficiency = ratio / plain_ratio`` (what the pipeline keeps of it) are
printed beside ``ratio``. ``cpu_util_N`` (worker CPU time / (wall x N)) shows how much of its
cores a session got. With ``--rounds N`` every measurement is repeated N times, alternating,
and each keeps its fastest round. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import multiprocessing
import tempfile
import time
from pathlib import Path

from pipeline.paths import manifests_dir

WARM_HOLD_S = 0.5  # a warm-up task holds its worker so the next one lands on another


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--manifest", default=str(manifests_dir() / "bench-scaling.toml"),
                        help="the workload (default: manifests/bench-scaling.toml)")
    parser.add_argument("--scale", type=float, default=1.0, metavar="F",
                        help="scale the workload's budgets and repeats")
    parser.add_argument("--rounds", type=int, default=1, metavar="N",
                        help="measure every case N times, alternating, and keep each one's "
                             "fastest round (for a machine shared with other jobs)")
    parser.add_argument("--no-plain", action="store_true",
                        help="skip the plain-process ceiling (Ray sessions only)")


def _warm(spec) -> int:
    """Build the problem in this worker process and hold the CPU a moment; returns the pid."""
    import os

    from pipeline.runner.worker import problem_for

    problem_for(spec)
    time.sleep(WARM_HOLD_S)
    return os.getpid()


def measure_ray(chains, workers: int) -> dict[str, float]:
    """One fresh embedded Ray session with ``workers`` CPUs; returns its numbers."""
    import ray

    from pipeline.runner.cluster import ray_session
    from pipeline.runner.driver import run_chains
    from pipeline.store import RunStore, load_runs

    with tempfile.TemporaryDirectory(prefix="bench-scaling-") as tmp:
        store = RunStore(Path(tmp) / "run")
        with ray_session(workers=workers) as cpus:
            warm = ray.remote(num_cpus=1)(_warm)
            ray.get([warm.remote(chains[0].runs[0].spec) for _ in range(2 * workers)])
            store.prepare("bench", "", {})
            t0 = time.perf_counter()
            summary = run_chains(chains, store, cluster_cpus=cpus)
            wall = time.perf_counter() - t0
        runs = load_runs(store.root)
    if summary.runs_failed:
        raise RuntimeError(f"{summary.runs_failed} benchmark run(s) failed: "
                           f"{summary.failures[0][2]}")
    return _numbers(summary.evaluations, wall, workers, float(runs["eval_cpu_s"].sum()),
                    float(runs["cpu_s"].sum()))


def measure_plain(chains, workers: int) -> dict[str, float]:
    """The same runs in a pool of ``workers`` plain processes: no Ray, no store."""
    from pipeline.runner.worker import execute_run

    jobs = [run for chain in chains for run in chain.runs]
    if any(job.previous for job in jobs):
        raise ValueError("the plain ceiling needs independent runs (no chained sampler)")
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(workers, mp_context=ctx) as pool:
        list(pool.map(_warm, [jobs[0].spec] * (2 * workers)))
        t0 = time.perf_counter()
        outcomes = [out for out, _ in pool.map(execute_run, jobs, [None] * len(jobs))]
        wall = time.perf_counter() - t0
    failed = [o for o in outcomes if o.status != "ok"]
    if failed:
        raise RuntimeError(f"{len(failed)} benchmark run(s) failed: {failed[0].reason}")
    return _numbers(sum(o.evaluations for o in outcomes), wall, workers,
                    sum(o.eval_cpu_s for o in outcomes), sum(o.cpu_s for o in outcomes))


def _numbers(evaluations: int, wall: float, workers: int, eval_cpu: float, cpu: float
             ) -> dict[str, float]:
    return {"evaluations": evaluations, "wall_s": wall, "evals_per_s": evaluations / wall,
            "eval_cpu_share": eval_cpu / cpu, "cpu_util": cpu / (wall * workers)}


def _print(label: str, r: dict[str, float]) -> None:
    print(f"{label}: {r['evaluations']} evaluations in {r['wall_s']:.1f} s = "
          f"{r['evals_per_s']:.1f} evals/s; {100 * r['eval_cpu_share']:.1f}% of worker CPU "
          f"in evaluate; workers got {100 * r['cpu_util']:.0f}% of their cores", flush=True)


def run(args: argparse.Namespace) -> int:
    from pipeline.jobs import expand
    from pipeline.manifest import load_manifest

    chains = expand(load_manifest(args.manifest, scale=args.scale))
    cases = [("ray", 1), ("ray", 2)] + ([] if args.no_plain else [("plain", 1), ("plain", 2)])
    best: dict[tuple[str, int], dict[str, float]] = {}
    for _ in range(max(args.rounds, 1)):
        for kind, workers in cases:
            r = (measure_ray if kind == "ray" else measure_plain)(chains, workers)
            if (kind, workers) not in best or r["evals_per_s"] > best[kind, workers]["evals_per_s"]:
                best[kind, workers] = r
            _print(f"{kind} {workers} worker{'s' if workers > 1 else ''}", r)
    ray1, ray2 = best["ray", 1], best["ray", 2]
    out = {"evals_per_s_1": ray1["evals_per_s"], "evals_per_s_2": ray2["evals_per_s"],
           "ratio": ray2["evals_per_s"] / ray1["evals_per_s"],
           "eval_cpu_share": ray2["eval_cpu_share"],
           "cpu_util_1": ray1["cpu_util"], "cpu_util_2": ray2["cpu_util"]}
    print(f"ratio 2/1 workers: {out['ratio']:.2f} (target >= 1.8); eval CPU share (2 workers): "
          f"{out['eval_cpu_share']:.3f} (target >= 0.90)")
    if not args.no_plain:
        out["plain_ratio"] = best["plain", 2]["evals_per_s"] / best["plain", 1]["evals_per_s"]
        out["ray_efficiency"] = out["ratio"] / out["plain_ratio"]
        print(f"the machine's own ceiling (2/1 plain processes, no Ray): {out['plain_ratio']:.2f};"
              f" the pipeline keeps {100 * out['ray_efficiency']:.0f}% of it")
    print(json.dumps({k: round(v, 4) for k, v in out.items()}))
    return 0
