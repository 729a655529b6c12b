"""``python -m pipeline bench scaling``: pipeline evaluations/s with 1 and with 2 Ray workers.

Runs the same small manifest (``manifests/bench-scaling.toml``: 32 independent runs of 64
evaluations) in a fresh embedded Ray session with 1 worker, then with 2, and prints each
session's evaluations/s, their ratio, and the share of worker CPU time spent inside the
problem's ``evaluate_batch`` (summed over the runs of the 2-worker session: ``eval_cpu_s /
cpu_s`` from ``runs.parquet``, i.e. process CPU inside the task, including the sampler and row
handling). Throughput is measured from the first submitted run to the last recorded one, after
a warm-up task per worker has built the problem (Ray start-up and the one-off model build are
excluded). Targets: ratio >= 1.8, eval CPU share >= 0.9. ``cpu_util_N`` (worker CPU time /
(wall x N)) shows how much of its cores a session got: on a machine shared with other jobs it
drops below 1 and the ratio with it. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from pipeline.paths import manifests_dir


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--manifest", default=str(manifests_dir() / "bench-scaling.toml"),
                        help="the workload (default: manifests/bench-scaling.toml)")
    parser.add_argument("--scale", type=float, default=1.0, metavar="F",
                        help="scale the workload's budgets and repeats")
    parser.add_argument("--rounds", type=int, default=1, metavar="N",
                        help="measure 1 and 2 workers N times, alternating, and keep each "
                             "one's fastest round (for a machine shared with other jobs)")


def _warm_up(spec, workers: int) -> None:
    """Build the problem once in every worker process (a few tasks per worker)."""
    import ray

    from pipeline.runner.worker import problem_for

    @ray.remote(num_cpus=1)
    def warm(s) -> int:
        import os

        problem_for(s)
        time.sleep(0.5)  # hold the CPU so the next warm-up task lands on another worker
        return os.getpid()

    ray.get([warm.remote(spec) for _ in range(2 * workers)])


def measure(manifest, workers: int) -> dict[str, float]:
    """One fresh embedded session with ``workers`` CPUs; returns its numbers."""
    from pipeline.jobs import expand
    from pipeline.runner.cluster import ray_session
    from pipeline.store import RunStore, load_runs

    chains = expand(manifest)
    with tempfile.TemporaryDirectory(prefix="bench-scaling-") as tmp:
        store = RunStore(Path(tmp) / "run")
        with ray_session(workers=workers) as cpus:
            from pipeline.runner.driver import run_chains

            _warm_up(chains[0].runs[0].spec, workers)
            store.prepare("bench", "", {})
            t0 = time.perf_counter()
            summary = run_chains(chains, store, cluster_cpus=cpus)
            wall = time.perf_counter() - t0
        runs = load_runs(store.root)
    if summary.runs_failed:
        raise RuntimeError(f"{summary.runs_failed} benchmark run(s) failed: "
                           f"{summary.failures[0][2]}")
    return {"evaluations": summary.evaluations, "wall_s": wall,
            "evals_per_s": summary.evaluations / wall,
            "eval_cpu_share": float(runs["eval_cpu_s"].sum() / runs["cpu_s"].sum()),
            "cpu_util": float(runs["cpu_s"].sum() / (wall * workers))}


def run(args: argparse.Namespace) -> int:
    from pipeline.manifest import load_manifest

    manifest = load_manifest(args.manifest, scale=args.scale)
    results: dict[int, dict[str, float]] = {}
    for workers in [1, 2] * max(args.rounds, 1):
        r = measure(manifest, workers)
        if workers not in results or r["evals_per_s"] > results[workers]["evals_per_s"]:
            results[workers] = r
        print(f"workers {workers}: {r['evaluations']} evaluations in {r['wall_s']:.1f} s = "
              f"{r['evals_per_s']:.1f} evals/s; {100 * r['eval_cpu_share']:.1f}% of worker CPU "
              f"in evaluate; workers got {100 * r['cpu_util']:.0f}% of their cores", flush=True)
    ratio = results[2]["evals_per_s"] / results[1]["evals_per_s"]
    share = results[2]["eval_cpu_share"]
    print(f"ratio 2/1 workers: {ratio:.2f} (target >= 1.8); eval CPU share (2 workers): "
          f"{share:.3f} (target >= 0.90)")
    print(json.dumps({"evals_per_s_1": round(results[1]["evals_per_s"], 3),
                      "evals_per_s_2": round(results[2]["evals_per_s"], 3),
                      "ratio": round(ratio, 3), "eval_cpu_share": round(share, 4),
                      "cpu_util_1": round(results[1]["cpu_util"], 3),
                      "cpu_util_2": round(results[2]["cpu_util"], 3)}))
    return 0
