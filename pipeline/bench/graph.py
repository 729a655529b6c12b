"""``python -m pipeline bench graph``: a whole transition graph at a reduced scale, projected.

Runs ``manifests/studio-graph.toml`` (56 transitions x 4000 samples at full scale) at
``--scale`` (default 0.05: 200 samples per run) through the real driver and store on the
embedded Ray (or ``--address``), and prints the transitions, evaluations, wall time,
evaluations/s, the idle worker share before the last run finished (``runner.utilization``), where
the workers' time went (evaluations vs the rest), and the projected wall time of the full graph
on this machine: the full manifest's evaluations / the measured evaluations/s. The rate is over
the session's whole driver loop (problem builds, the store's writes and the tail included), so
the projection is on the safe side: a full-scale run spends a smaller share on those. On a
shared machine the workers may get a fraction of their cores (printed as ``cpu_util``); the
second projection (``projected_full_h_cpu``) is what the same CPU per evaluation gives with
every worker on a core of its own.
``--export`` / ``--report`` also write the library and the report and print the page size.
The last line is one JSON object (``transitions``, ``evals_per_s``, ``idle_share``,
``projected_full_h``, ...).

``--full`` runs the manifest at its full budget (scale 1) into a run directory that is kept
and resumes (``--out``, default ``runs/bench-graph-full-<manifest name>``: the same command
again after an interruption goes on where it stopped), exports it, and prints the verdict
tally of ``clips/graph.json`` (``pipeline.bench.verdicts``); its last line is one JSON object
``{"transitions", "physics_better", "mixed", "crossfade_better", "no_transition", "failed",
"misses": {check: count}, "evals", "wall_s"}``: ``evals`` the evaluations of every run in the
directory, ``wall_s`` this command's wall time (run and export; a resumed run counts only
this session). ``--verdicts`` prints the same tally (and its JSON as the last line, instead of
the projection's) after a reduced-scale run.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

from pipeline.bench.progress import progress_printer
from pipeline.commands.scale_args import add_scale_arguments, scale_options
from pipeline.paths import manifests_dir


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--manifest", default=str(manifests_dir() / "studio-graph.toml"),
                        help="the graph (default: manifests/studio-graph.toml)")
    # None: 0.05, or 1 with --full (which takes no other scale)
    add_scale_arguments(parser, scale_default=None,
                        scale_help="scale budgets, random samples and repeats (default 0.05)")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="CPUs of the embedded Ray (default: all cores)")
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="run on an existing Ray cluster instead")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="keep the run directory here (default: a temporary one, removed)")
    parser.add_argument("--export", action="store_true", help="also export clips + library")
    parser.add_argument("--report", action="store_true", help="also render the report")
    parser.add_argument("--full", action="store_true",
                        help="the full budget into a resumable run directory (default "
                             "runs/bench-graph-full-<name>), exported; last line: the verdicts")
    parser.add_argument("--verdicts", action="store_true",
                        help="export and print the verdict tally as the last line")


def measure(manifest, out: Path, *, workers: int | None, address: str | None) -> dict:
    """Run ``manifest`` into ``out``; the numbers of the last JSON line (before projection)."""
    from pipeline.runner import run_manifest
    from pipeline.runner.utilization import utilization
    from pipeline.store import load_runs

    summary = run_manifest(manifest, out, address=address, workers=workers, force=True,
                           progress_fn=progress_printer())
    if summary.runs_failed:
        print(f"  {summary.runs_failed} run(s) failed, first: {summary.failures[0][2]}")
    runs = load_runs(out)
    u = utilization(summary.spans, summary.cluster_cpus)
    cpu, eval_cpu = float(runs["cpu_s"].sum()), float(runs["eval_cpu_s"].sum())
    return {"transitions": int(runs["transition"].nunique()), "runs": summary.runs_done,
            "failed": summary.runs_failed, "evaluations": summary.evaluations,
            "wall_s": summary.wall_s, "evals_per_s": summary.evaluations / summary.wall_s,
            "workers": summary.cluster_cpus, "idle_share": u.idle_share,
            "max_in_flight": summary.max_in_flight,
            "eval_cpu_share": eval_cpu / cpu if cpu > 0 else 0.0,
            "cpu_util": cpu / (u.window_s * u.cpus) if u.window_s > 0 else 0.0,
            "cpu_s_per_eval": cpu / max(summary.evaluations, 1)}


def _post(out: Path, args: argparse.Namespace, result: dict) -> None:
    if args.export or args.report:
        from pipeline.export import export_run

        t0 = time.perf_counter()
        summary = export_run(out)
        result["export_s"] = time.perf_counter() - t0
        print(f"export: {len(summary.exported)} transitions in {result['export_s']:.1f} s"
              + (f", {len(summary.skipped)} skipped" if summary.skipped else ""))
    if args.report:
        from reports import render_report

        t0 = time.perf_counter()
        page = render_report(out)
        result["report_s"] = time.perf_counter() - t0
        result["report_mb"] = page.stat().st_size / 1e6
        total = sum(p.stat().st_size for p in page.parent.rglob("*") if p.is_file())
        print(f"report: {page} {result['report_mb']:.2f} MB (all pages {total / 1e6:.1f} MB) "
              f"in {result['report_s']:.1f} s")


def verdict_result(out: Path, t0: float) -> dict:
    """Export ``out`` and tally its verdicts (``pipeline.bench.verdicts``), with ``evals`` (all
    runs' evaluations in ``out``) and ``wall_s`` (since ``t0``, ``time.perf_counter``)."""
    from pipeline.bench.verdicts import describe, graph_tally
    from pipeline.export import export_run
    from pipeline.store import load_runs

    t1 = time.perf_counter()
    summary = export_run(out)
    print(f"export: {len(summary.exported)} transitions in {time.perf_counter() - t1:.1f} s, "
          f"{sum(e.shipped == 'crossfade' for e in summary.exported)} of them ship the "
          "crossfade" + (f", {len(summary.via)} through a still state" if summary.via else "")
          + (f", {len(summary.failed)} failed" if summary.failed else ""))
    result = graph_tally(out)
    for line in describe(result):
        print(line)
    result["evals"] = int(load_runs(out)["evaluations"].sum())
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    return result


def run_full(args: argparse.Namespace) -> int:
    """``--full``: the manifest at its full budget, resumable, exported, verdicts tallied."""
    from pipeline.jobs import expand, summarize
    from pipeline.manifest import load_manifest
    from pipeline.runner import run_manifest

    if (args.scale not in (None, 1.0) or args.budget_scale != 1.0
            or args.repeats is not None):
        print("error: --full runs the manifest at its full budget; leave out --scale, "
              "--budget-scale and --repeats")
        return 2
    manifest = load_manifest(args.manifest)
    out = Path(args.out or f"runs/bench-graph-full-{manifest.name}")
    t0 = time.perf_counter()
    print(f"{manifest.name} at its full budget: {len(manifest.transitions)} transitions, "
          f"{summarize(expand(manifest)).evaluations:,} evaluations -> {out} (resumable)",
          flush=True)
    from pipeline.export.choice import retry_gate

    summary = run_manifest(manifest, out, address=args.address, workers=args.workers,
                           progress_fn=progress_printer(), notify=print,
                           retry_gate=retry_gate(out, workers=args.workers))
    if summary.interrupted:
        print(f"interrupted: run the same command again to resume {out}")
        return 130
    print(f"runs: {summary.runs_done} done, {summary.runs_skipped} already done, "
          f"{summary.runs_failed} failed; {summary.evaluations:,} evaluations in "
          f"{summary.wall_s:.0f} s")
    print(json.dumps(verdict_result(out, t0)))
    return 0


def run(args: argparse.Namespace) -> int:
    from pipeline.commands.validate import format_duration
    from pipeline.jobs import expand, summarize
    from pipeline.manifest import load_manifest

    if args.full:
        return run_full(args)
    args.scale = 0.05 if args.scale is None else args.scale
    t0 = time.perf_counter()
    manifest = load_manifest(args.manifest, **scale_options(args))
    full = summarize(expand(load_manifest(args.manifest)))
    tmp = None if args.out else tempfile.mkdtemp(prefix="bench-graph-")
    out = Path(args.out or tmp) / "run"
    try:
        print(f"{manifest.name} at scale {args.scale:g}: {len(manifest.transitions)} transitions, "
              f"{summarize(expand(manifest)).evaluations:,} evaluations", flush=True)
        r = measure(manifest, out, workers=args.workers, address=args.address)
        projected = full.evaluations / r["evals_per_s"]
        # with the cores to itself: the CPU the runs took per evaluation, on every worker
        cpu_projected = full.evaluations * r["cpu_s_per_eval"] / max(r["workers"], 1)
        r.update(full_evaluations=full.evaluations, projected_full_s=projected,
                 projected_full_h=projected / 3600, projected_full_h_cpu=cpu_projected / 3600)
        print(f"transitions {r['transitions']}, runs {r['runs']} ({r['failed']} failed), "
              f"{r['evaluations']:,} evaluations in {format_duration(r['wall_s'])} = "
              f"{r['evals_per_s']:.1f} evals/s on {r['workers']} workers")
        print(f"idle worker share before the last run finished: {100 * r['idle_share']:.1f}% "
              f"(target <= 5%); at most {r['max_in_flight']} runs in flight")
        print(f"where the workers' time went: {100 * r['cpu_util']:.0f}% of their cores as CPU, "
              f"{100 * r['eval_cpu_share']:.1f}% of that in evaluate_batch (the physics)")
        print(f"projected full graph ({full.transitions} transitions, "
              f"{full.evaluations:,} evaluations): {format_duration(projected)} "
              f"= {r['projected_full_h']:.2f} h at {r['evals_per_s']:.1f} evals/s (target <= 1 h)")
        print(f"  with both cores to itself ({1000 * r['cpu_s_per_eval']:.1f} ms CPU per "
              f"evaluation, as measured): {format_duration(cpu_projected)} "
              f"= {r['projected_full_h_cpu']:.2f} h")
        if args.verdicts:
            tallied = verdict_result(out, t0)
        else:
            _post(out, args, r)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    if args.verdicts:
        print(json.dumps(tallied))
        return 0
    print(json.dumps({k: round(v, 4) if isinstance(v, float) else v for k, v in r.items()}))
    return 0
