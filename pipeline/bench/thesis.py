"""``python -m pipeline bench thesis CASE``: one of the thesis's six experiments, reproduced.

Runs ``manifests/thesis/CASE.toml`` (case1 .. case6, or ``all`` one after the other) through the
real driver on Ray into ``<out>/<case>-b<budget>[-<extra samplers>]`` (default
``runs/bench-thesis``). The run directory is resumable and grows: the same command continues an
interrupted run, and a larger ``--repeats`` keeps the finished repeats and adds the others (a
run's id does not depend on the number of repeats).

``--repeats N`` keeps the thesis's budget per run (4000 samples, 250 of them random) and only
changes the repeats (the thesis: 50 for cases 1-2, 15 for cases 3-6); ``--budget-scale F``
shrinks the budget per run (for a quick look); ``--samplers`` adds the project's samplers beside
the thesis's ``sequential`` and ``independent``.

Into the run directory it writes ``bench/thesis.csv`` (``pipeline.bench.thesis_table``: per step
and sampler the mean final best with its interquartile range, the samples to reach the
independent sampler's final mean, the Mann-Whitney U p-value between the thesis's two samplers),
``bench/thesis.png`` (``pipeline.bench.thesis_figure``: the thesis's figure layout) and the
HTML report (``report/index.html``: the same table in its sampler section, with the figure).
Last line: one JSON object, per case ``sequential_vs_independent`` (step -> ratio of the mean
final bests), the ratios of every extra sampler, the budget, the repeats, the table's path.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from pipeline.bench.progress import progress_printer
from pipeline.paths import manifests_dir

CASES = tuple(f"case{k}" for k in range(1, 7))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", help="case1 .. case6 (manifests/thesis/CASE.toml), or all")
    parser.add_argument("--repeats", type=int, default=None, metavar="N",
                        help="repeats per sampler, the budget per run kept (default: the "
                        "thesis's, 50 for cases 1-2 and 15 for cases 3-6)")
    parser.add_argument("--budget-scale", type=float, default=1.0, metavar="F",
                        help="multiply the budget per run and its random samples by F "
                        "(default 1: the thesis's 4000 and 250)")
    parser.add_argument("--samplers", default=None, metavar="A,B",
                        help="samplers to run beside sequential and independent, e.g. cma-warm")
    parser.add_argument("--out", default=None,
                        help="parent of the run directories (default runs/bench-thesis)")
    parser.add_argument("--workers", type=int, default=None, help="Ray CPUs (default: all)")
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="join an existing Ray cluster (HOST:PORT from `ray start --head`)")
    parser.add_argument("--no-report", action="store_true", help="skip the HTML report")


def case_names(case: str) -> tuple[str, ...]:
    """The cases ``case`` names (``all``: the six); a ConfigError for any other name."""
    from pipeline.errors import ConfigError

    if case == "all":
        return CASES
    if case not in CASES:
        raise ConfigError(f"unknown case {case!r}; expected one of {', '.join(CASES)} or all",
                          field="CASE")
    return (case,)


def extra_samplers(text: str | None) -> tuple[str, ...]:
    """The ``--samplers`` beside the thesis's two, checked, in the order given."""
    from pipeline.samplers import check_sampler_name

    names = tuple(dict.fromkeys(s.strip() for s in (text or "").split(",") if s.strip()))
    for name in names:
        check_sampler_name(name, field="--samplers")
    return tuple(n for n in names if n not in ("sequential", "independent"))


def case_manifest(case: str, *, repeats: int | None, budget_scale: float,
                  extra: tuple[str, ...]):
    """The case's manifest with the repeats, budget scale and extra samplers applied."""
    import dataclasses

    from pipeline.manifest import load_manifest

    m = load_manifest(manifests_dir() / "thesis" / f"{case}.toml", budget_scale=budget_scale,
                      repeats=repeats)
    schedules = tuple(dataclasses.replace(s, samplers=s.samplers + extra) for s in m.schedules)
    return dataclasses.replace(m, schedules=schedules)


def run_dir(parent: Path, case: str, manifest, extra: tuple[str, ...]) -> Path:
    """``<parent>/<case>-b<budget per run>[-<extra samplers joined by +>]``."""
    budget = manifest.transitions[0].settings.samples
    return parent / (f"{case}-b{budget}" + (f"-{'+'.join(extra)}" if extra else ""))


def run_case(case: str, args: argparse.Namespace, *, progress_fn=None) -> tuple[dict, bool]:
    """Run one case and write its table, figure and report; returns (its JSON part, ok)."""
    from pipeline.bench import thesis_figure, thesis_table
    from pipeline.runner import run_manifest

    extra = extra_samplers(args.samplers)
    manifest = case_manifest(case, repeats=args.repeats, budget_scale=args.budget_scale,
                             extra=extra)
    out = run_dir(Path(args.out or "runs/bench-thesis"), case, manifest, extra)
    budget = manifest.transitions[0].settings.samples
    repeats = manifest.schedules[0].repeats
    print(f"bench thesis {case}: {manifest.description}; {budget} samples per run "
          f"({manifest.transitions[0].settings.random_samples} random) x {repeats} repeats -> "
          f"{out}", flush=True)
    t0 = time.monotonic()
    summary = run_manifest(manifest, out, address=args.address, workers=args.workers,
                           progress_fn=progress_fn or progress_printer(case))
    wall = time.monotonic() - t0
    frame = thesis_table.read_table(out)
    thesis_table.write_csv(frame, out / "bench" / "thesis.csv")
    thesis_figure.write_png(out, out / "bench" / "thesis.png", title=f"{case}: "
                            f"{manifest.description} ({repeats} repeats of {budget} samples)")
    if not args.no_report:
        from reports import render_report

        render_report(out)
    print_table(frame)
    part = {"sequential_vs_independent": thesis_table.step_ratios(frame),
            **{f"{s}_vs_independent": thesis_table.step_ratios(frame, s) for s in extra},
            "budget": budget, "repeats": repeats, "evaluations": int(summary.evaluations),
            "wall_s": round(wall, 1), "table": str(out / "bench" / "thesis.csv")}
    return part, summary.runs_failed == 0 and not summary.interrupted


def print_table(frame) -> None:
    """The table as the terminal shows it: a line per step and sampler."""
    import pandas as pd

    print(f"  {'step':<28}{'sampler':<13}{'runs':>5}{'final best (IQR)':>30}{'reach':>8}"
          f"{'p (MWU)':>9}")
    for r in frame.itertuples(index=False):
        step = f"{r.schedule} {r.vary}={r.value:g}"
        reach = "-" if pd.isna(r.reach) else str(r.reach)
        p = "" if pd.isna(r.p_mannwhitney) else f"{r.p_mannwhitney:.3g}"
        band = f"{r.final_mean:.4f} ({r.final_q25:.4f}-{r.final_q75:.4f})"
        print(f"  {step:<28}{r.sampler:<13}{r.runs:>5}{band:>30}{reach:>8}{p:>9}")


def run(args: argparse.Namespace) -> int:
    result, ok = {}, True
    for case in case_names(args.case):
        result[case], case_ok = run_case(case, args)
        ok = ok and case_ok
        if not case_ok:
            break  # interrupted or failed: the next command resumes here
    print(json.dumps(result))
    return 0 if ok else 1
