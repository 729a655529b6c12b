"""``python -m pipeline run MANIFEST``: run a manifest on Ray into a run directory.

A run directory of another manifest's run grows: finished runs the manifest still names are
kept, changed and new ones run (changed transitions may start warm), the others are retired
(``--prune`` deletes them; ``--force`` discards the whole directory instead).

Exit codes: 0 every run finished (ok, or ``no_transition``: it ran but its best is no better
than a hard cut, listed in the summary); 1 some run failed (recorded with its reason in
runs.parquet; the others continued), the export or the report failed, or the machine refused
a write (disk full, permission denied: one error line naming the path; the directory stays
resumable); 2 invalid manifest, a directory that is not a run directory, of another rig or
with a hand-edited library file, another driver writing the directory, or unreachable
cluster, with nothing written; 130 interrupted (Ctrl-C): the directory is complete up to the
last finished run, and the same command resumes it. A resume (or a grown manifest) first
verifies the kept runs' files and runs the damaged ones again.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from pipeline.commands import scale_args
from pipeline.commands.scale_args import add_scale_arguments, scale_options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("manifest", help="the manifest TOML file")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="run directory (default runs/<name>, runs/<name>-x<F> with --scale, "
                        "-b<F> with --budget-scale, -r<N> with --repeats)")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="CPUs of the embedded local Ray (default: all cores)")
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="join an existing Ray cluster: HOST:PORT from `ray start --head`, "
                             "or auto (the cluster `ray start` started on this machine); "
                             "default: RAY_ADDRESS when set (as `ray job submit` sets it), "
                             "else an embedded Ray on this machine")
    add_scale_arguments(parser)
    parser.add_argument("--force", action="store_true",
                        help="discard the run directory's runs and start over (without it, a "
                             "directory of another manifest's run keeps what is unchanged)")
    parser.add_argument("--prune", action="store_true",
                        help="after the run, delete the runs the manifest no longer names "
                             "(default: kept on disk, left out of report and export)")
    parser.add_argument("--keep-checkpoints", action="store_true",
                        help="keep every chain step's sampler checkpoint (default: the last)")
    parser.add_argument("--no-export", action="store_true", help="skip exporting clips")
    parser.add_argument("--no-report", action="store_true", help="skip the HTML report")
    parser.add_argument("--verbose", "-v", action="store_true",
                        help="print a line for every finished run")
    parser.add_argument("--no-estimate", action="store_true",
                        help="skip the half-second timing that projects the run's time")


class ProgressView:
    """Renders ``pipeline.runner.Progress`` snapshots: a rich bar on a terminal (runs done/total,
    evaluations/s, ETA), plain status lines every 15 s otherwise (CI logs)."""

    PLAIN_EVERY_S = 15.0

    def __init__(self, console, *, verbose: bool = False):
        self.console, self.verbose = console, verbose
        self._bar = self._task = None
        self._last_plain = -1e9

    def __enter__(self) -> "ProgressView":
        if self.console.is_terminal:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self._bar = Progress(
                TextColumn("runs {task.completed}/{task.total}"), BarColumn(),
                TextColumn("{task.fields[evals]}"), TextColumn("{task.fields[rate]} evals/s"),
                TextColumn("ETA {task.fields[eta]}"), TimeElapsedColumn(),
                console=self.console, transient=False)
            self._bar.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.__exit__(*exc)

    def update(self, p) -> None:
        from pipeline.commands.validate import format_duration

        if p.last and (self.verbose or ": failed:" in p.last or ": no transition:" in p.last):
            self.console.print(p.last, markup=False, highlight=False)
        if p.event:  # the cluster changed: a node lost or joined
            self.console.print(p.event, markup=False, highlight=False)
        rate, eta = f"{p.evals_per_s:.1f}", format_duration(p.eta_s)
        evals = f"{p.evals_done:,}/{p.evals_total:,} evals"
        if p.nodes_lost or p.runs_rerun:
            evals += f" ({p.nodes_lost} node(s) lost, {p.runs_rerun} run(s) re-run)"
        if self._bar is not None:
            if self._task is None:  # created on the first snapshot: elapsed excludes Ray start
                self._task = self._bar.add_task("runs", total=p.runs_total)
            self._bar.update(self._task, completed=p.runs_done, total=p.runs_total,
                             evals=evals, rate=rate, eta=eta)
        elif p.elapsed_s - self._last_plain >= self.PLAIN_EVERY_S or \
                (p.last and p.runs_done == p.runs_total):
            self._last_plain = p.elapsed_s
            print(f"runs {p.runs_done}/{p.runs_total} ({p.runs_failed} failed), {evals}, "
                  f"{rate} evals/s, ETA {eta}", flush=True)

    def print_summary(self, summary, out: Path) -> None:
        from pipeline.commands.validate import format_duration

        rate = summary.evaluations / summary.wall_s if summary.wall_s > 0 else 0.0
        self.console.print(
            f"{summary.runs_done} run(s) finished, {summary.runs_failed} failed, "
            f"{summary.runs_skipped} already done; {summary.evaluations:,} evaluations in "
            f"{format_duration(summary.wall_s)} ({rate:.1f}/s) -> {out}", highlight=False)
        if summary.nodes_lost or summary.runs_rerun:
            lost = ", ".join(summary.nodes_lost) or "none"
            self.console.print(f"cluster: {len(summary.nodes_lost)} node(s) lost ({lost}), "
                               f"{summary.runs_rerun} run(s) re-run on the others",
                               markup=False, highlight=False)
        for run_id, transition, reason in summary.failures[:20]:
            self.console.print(f"  failed {transition} {run_id}: {reason}", markup=False,
                               highlight=False)
        for run_id, transition, reason in summary.no_transition[:20]:
            self.console.print(f"  no transition {transition} {run_id}: {reason}", markup=False,
                               highlight=False)


def default_out(manifest) -> Path:
    """``runs/<name>``, with ``-x<F>``, ``-b<F>``, ``-r<N>`` for the sizes applied."""
    return scale_args.default_out(manifest)


def _post_steps(run_dir: Path, args: argparse.Namespace, console) -> bool:
    """Export clips (``pipeline.export.export_run``) and render the report
    (``reports.render_report``) when those packages are installed, holding the directory's
    lock. A failure is reported on one line and makes the exit code 1 (the runs are safe on
    disk: `export` and `report` redo just these steps); returns True when all went well."""
    from pipeline.cli import one_line
    from pipeline.lock import RunDirLock

    steps = [("pipeline.export", "export_run", args.no_export, "clips"),
             ("reports", "render_report", args.no_report, "report")]
    ok = True
    with RunDirLock(run_dir):
        for module, name, skip, what in steps:
            if skip:
                continue
            try:
                fn = getattr(importlib.import_module(module), name)
            except (ImportError, AttributeError):
                continue
            try:
                result = fn(run_dir)
            except Exception as exc:  # noqa: BLE001 - reported, runs stay valid
                print(f"error: {what} failed: {one_line(exc)}", file=sys.stderr)
                if isinstance(exc, OSError):  # a full disk fails the next step too
                    return False
                ok = False
                continue
            # a run that found no transition is a recorded outcome (listed in the run
            # summary), not a failed export; anything else skipped is one
            failed = getattr(result, "failed", [])
            if failed:
                ok = False
                print(f"error: {what}: {len(failed)} transition(s) not exported: " + "; ".join(
                    f"{name} ({one_line(reason)})" for name, reason in failed), file=sys.stderr)
            console.print(f"{what}: written under {run_dir}", highlight=False)
    return ok


def _print_projection(manifest, args: argparse.Namespace, console) -> None:
    """The run's own projected time, before it starts: its evaluations x the CPU time of one
    evaluation of its first transition (a half-second timing, as ``validate`` does) / the
    workers; on a machine that other work shares, also divided by the share of a core the
    timing got. The progress line's ETA then follows the real rate."""
    import os

    from pipeline.commands.validate import format_duration
    from pipeline.jobs import expand, summarize
    from pipeline.runner.calibrate import calibrate

    import time

    chains = expand(manifest)
    evaluations = summarize(chains).evaluations
    t0 = time.perf_counter()
    try:
        cal = calibrate(chains, seconds=0.5)
    except Exception as exc:  # noqa: BLE001 - a problem that does not build: the runs record why
        console.print(f"projected: unavailable ({type(exc).__name__}: {exc})", markup=False)
        return
    cpu = cal.per_evaluation_s * evaluations
    # the share of a core the timing got: below 1 on a machine that other work shares
    share = min(cal.seconds / max(time.perf_counter() - t0 - cal.build_s, 1e-9), 1.0)
    workers = args.workers or os.cpu_count() or 1
    if args.address:
        where = "divided by the cluster's CPUs"
    else:
        where = f"about {format_duration(cpu / workers)} on {workers} worker(s) with a core each"
        if share < 0.8:
            where += (f", {format_duration(cpu / workers / share)} at this machine's load (the "
                      f"timing got {100 * share:.0f}% of a core)")
    console.print(f"projected: {evaluations:,} evaluations x {1000 * cal.per_evaluation_s:.1f} "
                  f"ms CPU = {format_duration(cpu)} of CPU; {where} (whole manifest, "
                  "finished runs included)", highlight=False)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from pipeline.manifest import load_manifest
    from pipeline.runner import run_manifest

    manifest = load_manifest(args.manifest, **scale_options(args))  # ManifestError -> exit 2
    for warning in manifest.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    if args.workers is not None and (args.workers < 1 or args.address):
        print(f"error: --workers: must be >= 1 and applies to the embedded Ray only "
              f"(a cluster joined with --address uses all its CPUs), got {args.workers}",
              file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else default_out(manifest)
    console = Console(stderr=False)
    if not args.no_estimate:
        _print_projection(manifest, args, console)

    def note(message: str) -> None:
        console.print(f"note: {message}", markup=False, highlight=False, soft_wrap=True)

    def tell_plan(delta) -> None:
        from pipeline.commands.validate import library_lines

        if delta.grows:
            for line in library_lines(delta, out):
                console.print(line, markup=False, highlight=False)

    from pipeline.export.choice import retry_gate

    with ProgressView(console, verbose=args.verbose) as view:
        summary = run_manifest(manifest, out, address=args.address, workers=args.workers,
                               force=args.force, progress_fn=view.update,
                               keep_checkpoints=args.keep_checkpoints, prune=args.prune,
                               plan_fn=tell_plan, notify=note,
                               retry_gate=retry_gate(out, workers=args.workers))
    view.print_summary(summary, out)
    if summary.interrupted:
        console.print(f"interrupted: re-run the same command to resume {out}")
        return 130
    posted = _post_steps(out, args, console)
    return 1 if summary.runs_failed or not posted else 0
