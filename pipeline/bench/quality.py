"""``python -m pipeline bench quality``: is the exported clip better than the crossfade?

Runs ``manifests/bench-quality.toml`` (stand -> crouch one footstep forward, walk -> crouch,
crouch -> stand, stand -> walk; 4000 samples, 3 seeds, the sampler ``--sampler``, default
``pipeline.defaults.SAMPLER``) through the real pipeline (``run_manifest`` on Ray,
then ``export_run`` exactly as ``run`` exports) into a run directory under ``runs/`` (so an
interrupted bench resumes), then measures every transition's exported clip as the report
does (``reports.transitions.build_motion``): the unblended physics, the exported physics and
the crossfade on every report metric, the shipping targets (docs/design.md#shipping-verdict) and the
verdict, and the goal parts of the physics clip. ``--quick`` runs tiny budgets (CI; the numbers mean
nothing).

Last line: one JSON object, per transition and ``worst`` (the largest over transitions):
``foot_sliding``, ``foot_sliding_crossfade`` (m/s), ``foot_sliding_ratio`` (exported physics
/ crossfade), ``penetration_m``, ``self_penetration_m`` (the deepest overlap of two body parts
that are not joined), ``seam_out``, ``seam_out_crossfade`` (m/s), ``seam_out_ratio``,
``end_pose_error_m`` (at the last frame), ``jerk_ratio_vs_unblended``. NaN (no grounded foot,
no ok run) is written as null.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path

KEYS = ("foot_sliding", "foot_sliding_crossfade", "foot_sliding_ratio", "penetration_m",
        "self_penetration_m", "seam_out", "seam_out_crossfade", "seam_out_ratio", "end_pose_error_m",
        "jerk_ratio_vs_unblended")
QUICK = {"samples": 16, "random_samples": 8, "batch_size": 8}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from pipeline.clipend.options import END_TREATMENTS
    from pipeline.defaults import SAMPLER as DEFAULT_SAMPLER
    from pipeline.samplers import SAMPLER_NAMES

    parser.add_argument("--sampler", default=DEFAULT_SAMPLER, choices=SAMPLER_NAMES,
                        help=f"the sampler of every run (default {DEFAULT_SAMPLER})")
    parser.add_argument("--seeds", type=int, default=3, help="runs per transition (default 3)")
    parser.add_argument("--quick", action="store_true",
                        help="tiny budgets (16 samples per run): checks the bench, not quality")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="run directory (default runs/bench-quality-<sampler>[-quick])")
    parser.add_argument("--transitions", default=None, metavar="A-B,...",
                        help="only these transitions (names as in the JSON, e.g. stand-crouch; "
                             "default run directory runs/bench-quality-<sampler>-<names>)")
    parser.add_argument("--end", default=None, choices=END_TREATMENTS,
                        help="the exported clips' end treatment (default: the manifest's)")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="CPUs of the embedded local Ray (default: all cores)")


def bench_manifest(*, sampler: str, seeds: int, quick: bool,
                   only: tuple[str, ...] | None = None):
    """The bench's manifest with the sampler, seeds and (``quick``) budgets applied, and
    only the transitions named in ``only`` (ValueError naming an unknown one)."""
    from pipeline.manifest import load_manifest
    from pipeline.paths import manifests_dir

    m = load_manifest(manifests_dir() / "bench-quality.toml")
    transitions = m.transitions
    if only:
        names = [t.name for t in transitions]
        unknown = [n for n in only if n not in names]
        if unknown:
            raise ValueError(f"--transitions: unknown {', '.join(unknown)}; "
                             f"bench-quality.toml has {', '.join(names)}")
        transitions = tuple(t for t in transitions if t.name in only)
    if quick:
        transitions = tuple(dataclasses.replace(t, settings=dataclasses.replace(
            t.settings, **QUICK)) for t in transitions)
    return dataclasses.replace(m, samplers=(sampler,), repeats=seeds, transitions=transitions)


def run(args: argparse.Namespace) -> int:
    from pipeline.export import export_run
    from pipeline.runner import run_manifest

    if args.seeds < 1:
        print("error: --seeds must be >= 1")
        return 2
    only = tuple(n.strip() for n in args.transitions.split(",")) if args.transitions else None
    try:
        manifest = bench_manifest(sampler=args.sampler, seeds=args.seeds, quick=args.quick,
                                  only=only)
    except ValueError as exc:
        print(f"error: {exc}")
        return 2
    # a subset gets a run directory of its own (a run directory holds one manifest)
    subset = f"-{'+'.join(t.name for t in manifest.transitions)}" if only else ""
    out = Path(args.out or f"runs/bench-quality-{args.sampler}{'-quick' if args.quick else ''}"
               f"{subset}")
    end = args.end or manifest.export_end
    s = manifest.transitions[0].settings
    print(f"bench quality: {len(manifest.transitions)} transitions x {args.seeds} seed(s), "
          f"{s.samples} samples each, sampler {args.sampler}, end {end} -> {out}",
          flush=True)
    summary = run_manifest(manifest, out, workers=args.workers)
    if summary.interrupted:
        print(f"interrupted: run the same command again to resume {out}")
        return 130
    print(f"runs: {summary.runs_done} done, {summary.runs_skipped} already done, "
          f"{summary.runs_failed} failed; {summary.evaluations:,} evaluations in "
          f"{summary.wall_s:.0f} s", flush=True)
    export_run(out, end=end)
    results = measure_run(out, end=end)
    for name, res in results.items():
        print_transition(name, res)
    print(json.dumps(summary_json(results), allow_nan=False))
    return 0


def measure_run(run_dir: Path, *, end: str | None = None) -> dict[str, dict]:
    """transition -> {"row", "motion" (None without an ok run), "error"} for a run directory
    that has been exported (``end``: its end treatment; None: the run's manifest's)."""
    from reports.data import load_run_dir
    from reports.transitions import best_runs, build_motion, describe_failure

    data = load_run_dir(run_dir)
    out: dict[str, dict] = {}
    for name, row in best_runs(data.runs, data.exports, data.root).items():
        res = {"row": row, "motion": None, "error": "no run finished ok" if row is None else "",
               "runs": data.runs[data.runs["transition"] == name]}
        if row is not None:
            try:
                res["motion"] = build_motion(data.root, row, end=end)
            except Exception as exc:  # noqa: BLE001 - reported per transition
                res["error"] = describe_failure(exc)
        out[name] = res
    return out


def _ratio(a: float, b: float) -> float:
    from pipeline.quality.verdict import ratio

    return ratio(a, b)


def transition_numbers(motion) -> dict[str, float]:
    """The JSON keys of one transition (NaN where not measurable)."""
    if motion is None:
        return {k: math.nan for k in KEYS}
    p, c, u = (motion.metrics[k] for k in ("physics", "crossfade", "unblended"))
    return {"foot_sliding": p.foot_sliding, "foot_sliding_crossfade": c.foot_sliding,
            "foot_sliding_ratio": _ratio(p.foot_sliding, c.foot_sliding),
            "penetration_m": p.ground_penetration, "self_penetration_m": p.self_penetration,
            "seam_out": p.seam_out,
            "seam_out_crossfade": c.seam_out, "seam_out_ratio": _ratio(p.seam_out, c.seam_out),
            "end_pose_error_m": p.end_pose_error,
            "jerk_ratio_vs_unblended": _ratio(p.jerk, u.jerk)}


def summary_json(results: dict[str, dict]) -> dict:
    """Per transition the ``KEYS``, and ``worst``: each key's largest value over transitions."""
    per = {name: transition_numbers(res["motion"]) for name, res in results.items()}
    worst = {}
    for k in KEYS:
        vals = [v[k] for v in per.values() if math.isfinite(v[k])]
        worst[k] = max(vals) if vals else math.nan
    clean = (lambda d: {k: (float(v) if math.isfinite(v) else None) for k, v in d.items()})
    return {**{name: clean(v) for name, v in per.items()}, "worst": clean(worst)}


def print_transition(name: str, res: dict) -> None:
    from pipeline.quality.metrics import METRIC_ROWS

    runs = res["runs"]
    fits = ", ".join(f"{f:.4f}" if math.isfinite(f) else "-" for f in runs["best_fitness"])
    print(f"\n== {name}: runs {', '.join(runs['status'].astype(str))}; best f per seed {fits}")
    m = res["motion"]
    if m is None:
        print(f"   no clip: {res['error']}")
        return
    p, c, u = (m.metrics[k] for k in ("physics", "crossfade", "unblended"))
    print(f"   {'metric':34s} {'unblended':>11s} {'exported':>11s} {'crossfade':>11s}")
    for attr, label, unit, _ in METRIC_ROWS:
        vals = [getattr(x, attr) for x in (u, p, c)]
        print(f"   {label + ' (' + unit + ')':34s} " + " ".join(f"{v:11.4g}" for v in vals))
    row = res["row"]
    parts = ", ".join(f"{k} {row[f'best_{k}']:.4g}" for k in
                      ("f_E", "mu_P", "mu_R", "mu_V", "mu_J", "mu_D", "t_max"))
    print(f"   physics clip (end {m.end}): f {row['best_fitness']:.4f}; {parts}")
    n = len(m.physics)
    missed = [f"{x.name} {x.value:.3g} > {x.limit:.3g}" for x in m.checks
              if not x.ok and x.name != "falls"]
    if n < 2:
        missed = ["a hard cut: the best trajectory stops at its first frame"]
    if m.fall:
        missed.append(f"falls: {m.fall}")
    print(f"   verdict: {m.verdict}"
          + (f" (missed: {'; '.join(missed)})" if missed else " (every target met)"))
