"""``python -m pipeline validate MANIFEST``: check a manifest and print what it would run.

Prints the transitions, chains, runs and total evaluations, and a CPU-time estimate from a
one-second calibration of the first transition's evaluations. With ``--explain`` also what
every transition's defaults resolved to and why (``pipeline.manifest.explain``). With ``--out DIR`` (a run
directory) also what a run into DIR would keep, re-run, add, retire and warm start
(``pipeline.runner.incremental``). Exit 0 when valid; an invalid manifest (or a DIR that cannot
take it: another rig, a hand-edited file) prints the error and exits 2.
"""

from __future__ import annotations

import argparse
import os
import sys

from pipeline.commands.scale_args import add_scale_arguments, scale_options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("manifest", help="the manifest TOML file")
    add_scale_arguments(parser)
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="workers to estimate the wall time for (default: all cores)")
    parser.add_argument("--no-calibrate", action="store_true",
                        help="skip the one-second timing (no CPU estimate)")
    parser.add_argument("--explain", action="store_true",
                        help="also print per transition what each default resolved to and why "
                             "(still or moving, and the measured speeds that decided it)")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="a run directory: say what a run into it would keep, re-run, add "
                             "and retire")


def format_duration(seconds: float) -> str:
    """'1h 02m', '4m 10s', '12.3 s'."""
    if seconds != seconds or seconds == float("inf"):
        return "unknown"
    if seconds < 60:
        return f"{seconds:.1f} s"
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}h {m:02d}m" if h else f"{m}m {s:02d}s"


def _print_manifest(manifest, chains) -> int:
    from pipeline.jobs import summarize

    s = summarize(chains)
    print(f"manifest     {manifest.name}  ({manifest.source})")
    print(f"rig          {manifest.rig}, seed {manifest.seed}"
          + (f", scale {manifest.scale:g}" if manifest.scale != 1 else "")
          + (f", budget scale {manifest.budget_scale:g}" if manifest.budget_scale != 1 else "")
          + (f", repeats {manifest.repeats_set}" if manifest.repeats_set else ""))
    print(f"states       {len(manifest.states)}: "
          + ", ".join(f"{st.name} ({os.path.basename(st.clip)} @ {st.at:g} s)"
                      for st in manifest.states))
    print(f"transitions  {s.transitions}: " + ", ".join(t.name for t in manifest.transitions))
    for sched in manifest.schedules:
        values = ", ".join(f"{v:g}" for v in sched.values)
        print(f"schedule     {sched.name}: {sched.vary} = [{values}] x "
              f"{'/'.join(sched.samplers)} x {sched.repeats} repeat(s)")
    for name, n_chains, n_runs, evals in s.by_schedule:
        print(f"  {name:<11} {n_chains} chains, {n_runs} runs, {evals:,} evaluations")
    print(f"chains       {s.chains}")
    print(f"runs         {s.runs}")
    print(f"evaluations  {s.evaluations:,}")
    if s.retry_runs:
        print(f"retries      up to {s.retry_runs} runs, {s.retry_evaluations:,} evaluations "
              "(only for transitions whose clip is not physics better)")
    return s.evaluations


def library_lines(delta, out) -> list[str]:
    """What a run into ``out`` does (``pipeline.runner.incremental.Delta``), as lines."""
    prev = delta.previous
    if prev is None or prev.fingerprint is None:
        return [f"library      {out}: a new run directory"]
    # retries not yet run are counted apart: they run only where a clip asks (pipeline.retries)
    retry = {r.run_id for c in delta.chains if c.retry for r in c.runs}
    resumed, changed, added = ([r for r in ids if r not in retry]
                               for ids in (delta.resumed, delta.changed, delta.added))
    waiting = len(retry & set(delta.resumed + delta.changed + delta.added))
    later = f"; {waiting} retry run(s) where a clip asks for one" if waiting else ""
    if not delta.grows:
        return [f"library      {out}: this manifest's run; {len(delta.kept)} run(s) finished, "
                f"{len(resumed) + len(changed) + len(added)} to run (a resume){later}"]
    restored = f" ({len(delta.restored)} restored from retired)" if delta.restored else ""
    lines = [f"library      {out}: {len(delta.kept)} run(s) kept{restored}, "
             f"{len(resumed)} resumed, {len(changed)} changed, "
             f"{len(added)} added, {len(delta.retired)} retired{later}"]
    for label, ids in (("changed", changed), ("added", added), ("resumed", resumed)):
        if ids:
            lines.append(f"  {label:<10} " + ", ".join(delta.transitions(ids))
                         + f" ({len(ids)} run(s))")
    if delta.retired:
        gone = dict.fromkeys(str(prev.rows[r]["transition"]) for r in delta.retired)
        lines.append(f"  retired    {', '.join(gone)} ({len(delta.retired)} run(s); kept on "
                     "disk, left out of report and export; run --prune deletes them)")
    for chain_id, start in delta.warm.items():
        job = next(c for c in delta.chains if c.chain_id == chain_id).runs[0]
        if start.source_step < 0:  # ran warm before: kept or resumed, nothing new to say
            continue
        lines.append(f"  warm       {job.transition} {job.schedule}/{job.sampler} #{job.repeat} "
                     f"<- run {start.source_run_id} step {start.source_step} "
                     f"({'; '.join(start.changes)})")
    for cold_id, why in delta.cold.items():
        job = next(c for c in delta.chains if c.chain_id == cold_id).runs[0]
        lines.append(f"  cold       {job.transition} {job.schedule}/{job.sampler} #{job.repeat}: "
                     f"{why}")
    return lines


def _print_estimate(chains, evaluations: int, workers: int) -> None:
    from pipeline.errors import PipelineError
    from pipeline.runner.calibrate import calibrate

    try:
        cal = calibrate(chains)
    except PipelineError:
        raise
    except Exception as exc:  # the core is missing or broken: the manifest may still be fine
        print(f"estimate     unavailable ({type(exc).__name__}: {exc})")
        return
    cpu = cal.per_evaluation_s * evaluations
    print(f"calibration  {cal.transition}: {cal.evaluations} evaluations in "
          f"{cal.seconds:.2f} s CPU = {1000 * cal.per_evaluation_s:.1f} ms each "
          f"(problem built in {cal.build_s:.1f} s)")
    print(f"CPU estimate {format_duration(cpu)} of CPU; about {format_duration(cpu / workers)} "
          f"on {workers} worker(s)")


def _print_library(manifest, chains, out: str) -> int:
    """Print what a run into ``out`` would do; returns the evaluations it would make."""
    import pipeline
    from pipeline.manifest import fingerprint
    from pipeline.runner.incremental import load_warm_states, plan_library
    from pipeline.store import RunStore

    fp = fingerprint(manifest, pipeline.__version__)
    run_ids = {j.run_id for c in chains for j in c.runs}  # recognise a resume as `run` does
    RunStore(out).check(fp, grow=True, run_ids=run_ids)  # StoreError: not a run directory
    delta = plan_library(out, manifest, chains, fp)
    load_warm_states(out, delta)  # StoreError: a warm start's state is missing or foreign
    for line in library_lines(delta, out):
        print(line)
    todo = {*delta.resumed, *delta.changed, *delta.added}
    evaluations = sum(j.settings.samples for c in delta.chains for j in c.runs
                      if j.run_id in todo)
    print(f"to run       {len(todo)} run(s), {evaluations:,} evaluations")
    return evaluations


def run(args: argparse.Namespace) -> int:
    from pipeline.jobs import expand
    from pipeline.manifest import load_manifest

    manifest = load_manifest(args.manifest, **scale_options(args))  # ManifestError -> exit 2
    for warning in manifest.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    chains = expand(manifest)
    evaluations = _print_manifest(manifest, chains)
    if args.explain:
        from pipeline.manifest.explain import explain_lines

        for line in explain_lines(manifest, chains):
            print(line)
    if args.out:
        evaluations = _print_library(manifest, chains, args.out)
    if not args.no_calibrate:
        _print_estimate(chains, evaluations, args.workers or os.cpu_count() or 1)
    print("valid")
    return 0
