"""``python -m pipeline bench optimizer``: the samplers on the real physics, by budget.

The workload is ``manifests/bench-optimizer.toml`` (stand -> crouch one footstep forward, its
reverse, stand -> walk, walk -> crouch, walk -> stand, crouch -> walk, RobotExpressive Walking ->
Idle, CMU walk -> crouch). The bench sets the samplers, the seeds (repeats) and the budget, runs
every (transition, sampler, seed) as one run through the real driver on Ray (all cores) into a
run directory (resumable: the same command continues an interrupted benchmark), then reads the
curves back and prints, per transition and sampler, the mean best fitness after
250/500/1000/2000/4000 evaluations with the spread over seeds, the mean cut time of the best
clips, and the evaluations the mean curve needs to reach ``independent``'s mean best at 4000.

Each run is one single-step chain, so ``sequential`` and ``restart-best`` are the
``independent`` algorithm and ``cma-warm`` is ``cma`` there (they differ only across the steps
of a schedule); the default sampler list skips those duplicates (``--samplers all`` runs them).

Writes ``bench.parquet`` (one row per run and budget: ``pipeline.bench.budgets.ROW_COLUMNS``)
beside the run directory's own store; ``python -m pipeline report DIR`` draws its curves.
Last line: one JSON object with ``best_at_4000`` (transition -> sampler -> mean),
``default_sampler``, ``default_vs_independent_at_4000`` and ``cma_vs_independent_at_4000``
(geometric means over transitions of the ratio of mean bests), and more. With a budget under
4000 (``--quick``) the ``*_4000`` keys hold the values at ``reference_budget``.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import time
from pathlib import Path

from pipeline.bench import budgets as bd
from pipeline.bench.progress import progress_printer
from pipeline.paths import manifests_dir

DISTINCT_SAMPLERS = ("independent", "cma", "random")
SWEEP_SAMPLERS = ("independent", "sequential", "cma-warm")
# what a sampler is in a single-step chain (the default's ratio when it was not run itself)
SINGLE_RUN_EQUIVALENT = {"sequential": "independent", "restart-best": "independent",
                         "cma-warm": "cma"}
QUICK_TRANSITIONS = ("stand-crouch", "walk-crouch")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--manifest", default=str(manifests_dir() / "bench-optimizer.toml"),
                        help="the transitions (default: manifests/bench-optimizer.toml)")
    parser.add_argument("--quick", action="store_true",
                        help="smoke test: 2 transitions, 2 seeds, 64 evaluations")
    parser.add_argument("--long", action="store_true", help="budgets up to 16000 evaluations")
    parser.add_argument("--seeds", type=int, default=None, help="seeds per sampler (default 5)")
    parser.add_argument("--budget", type=int, default=None,
                        help="evaluations per run (default 4000; 16000 with --long)")
    parser.add_argument("--samplers", default=None,
                        help="comma-separated sampler names, or 'all' (default: "
                        f"{','.join(DISTINCT_SAMPLERS)}; with --sweep {','.join(SWEEP_SAMPLERS)})")
    parser.add_argument("--sweep", default=None, metavar="CASE",
                        help="a thesis sweep instead (case3 .. case6: manifests/thesis/CASE.toml, "
                        "its schedule and budget), to compare chained samplers step by step")
    parser.add_argument("--transitions", default=None,
                        help="comma-separated subset of the manifest's transitions")
    parser.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                        help="a SamplerConfig field for every sampler, e.g. cma_sigma0=0.01")
    parser.add_argument("--out", default=None, help="parent of the run directory "
                        "(default runs/bench-optimizer)")
    parser.add_argument("--workers", type=int, default=None, help="Ray CPUs (default: all)")


def _options(pairs: list[str]) -> tuple[tuple[str, float], ...]:
    from pipeline.errors import ConfigError
    from pipeline.samplers import SamplerConfig

    out = []
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep:
            raise ConfigError(f"expected KEY=VALUE, got {pair!r}", field="--option")
        try:
            number = int(value) if value.strip().lstrip("-").isdigit() else float(value)
        except ValueError:
            raise ConfigError(f"expected a number, got {value!r}", field=f"--option {key}")
        out.append((key.strip(), number))
    SamplerConfig.from_dict(dict(out), source="--option")  # one clear error per bad field
    return tuple(sorted(out))


def bench_manifest(args: argparse.Namespace):
    """The manifest with the bench's samplers, seeds, budget and transitions applied."""
    from pipeline.errors import ConfigError
    from pipeline.manifest import load_manifest
    from pipeline.samplers import SAMPLER_NAMES, check_sampler_name

    sweep = args.sweep is not None
    m = load_manifest(manifests_dir() / "thesis" / f"{args.sweep}.toml" if sweep
                      else args.manifest)
    default = ",".join(SWEEP_SAMPLERS if sweep else DISTINCT_SAMPLERS)
    samplers = args.samplers or default
    names = SAMPLER_NAMES if samplers == "all" else \
        tuple(s.strip() for s in samplers.split(",") if s.strip())
    for name in names:
        check_sampler_name(name, field="--samplers")
    wanted = args.transitions.split(",") if args.transitions else \
        (QUICK_TRANSITIONS if args.quick and not sweep else [t.name for t in m.transitions])
    known = [t.name for t in m.transitions]
    for name in wanted:
        if name not in known:
            raise ConfigError(f"unknown transition {name!r}; valid: {', '.join(known)}",
                              field="--transitions")
    budget = args.budget or (64 if args.quick else 16000 if args.long else 4000)
    transitions = tuple(
        dataclasses.replace(t, settings=dataclasses.replace(
            t.settings, samples=budget,
            random_samples=_random_samples(t.settings.random_samples, budget, args.quick)))
        for t in m.transitions if t.name in wanted)
    repeats = args.seeds or (2 if args.quick else 5)
    schedules = tuple(dataclasses.replace(s, samplers=names, repeats=repeats)
                      for s in m.schedules) if sweep else ()
    return dataclasses.replace(m, transitions=transitions, schedules=schedules, samplers=names,
                               repeats=repeats, sampler_options=_options(args.option))


def _random_samples(manifest_value: int, budget: int, quick: bool) -> int:
    """The manifest's uniform samples per run, a quarter of a quick budget at most."""
    return min(manifest_value, budget // 4) if quick else min(manifest_value, budget)


def run_dir(args: argparse.Namespace, manifest) -> Path:
    """``<out>/<budget>x<seeds>-<hash of transitions, samplers, options>``."""
    name = "bench-optimizer" + (f"-{args.sweep}" if args.sweep else "")
    parent = Path(args.out or ("runs/" + name + ("-quick" if args.quick else "")))
    key = json.dumps([manifest.name, [t.name for t in manifest.transitions],
                      list(manifest.samplers), list(manifest.sampler_options), manifest.seed])
    tag = hashlib.sha256(key.encode()).hexdigest()[:8]
    budget = manifest.transitions[0].settings.samples
    return parent / f"{budget}x{manifest.repeats}-{tag}"


def run(args: argparse.Namespace) -> int:
    from pipeline.runner import run_manifest
    from pipeline.defaults import SAMPLER as DEFAULT_SAMPLER
    from pipeline.store import load_curves, load_runs

    manifest = bench_manifest(args)
    out = run_dir(args, manifest)
    budget = manifest.transitions[0].settings.samples
    grid = tuple(b for b in (bd.LONG_BUDGETS if budget > 4000 else bd.BUDGETS) if b <= budget)
    grid = grid if budget in grid else grid + (budget,)
    print(f"bench optimizer: {len(manifest.transitions)} transitions x "
          f"{len(manifest.samplers)} samplers x {manifest.repeats} seeds x {budget} evaluations "
          f"-> {out}", flush=True)
    t0 = time.monotonic()
    summary = run_manifest(manifest, out, workers=args.workers, progress_fn=progress_printer())
    wall = time.monotonic() - t0
    runs, curves = load_runs(out), load_curves(out)
    rows = bd.budget_rows(runs, curves, grid, options=json.dumps(manifest.sampler_options))
    rows.to_parquet(out / "bench.parquet", index=False)
    result = _print_tables(runs, curves, rows, grid, budget)
    result["chained_steps_reach"] = _chained_reach(rows, result["samples_to_independent"])
    result.update(default_sampler=DEFAULT_SAMPLER, reference_budget=min(4000, budget),
                  budget=budget, seeds=manifest.repeats, options=dict(manifest.sampler_options),
                  wall_s=round(wall, 1), evaluations=int(summary.evaluations), run_dir=str(out),
                  **_ratios(rows, min(4000, budget), DEFAULT_SAMPLER))
    print(json.dumps(result))
    return 0 if summary.runs_failed == 0 and not summary.interrupted else 1


def _print_tables(runs, curves, rows, grid, budget) -> dict:
    """Per group (transition or sweep step): a line per sampler; returns best_at_4000 and
    samples_to_independent (group -> sampler -> value)."""
    stats = bd.summary(rows)
    ref_budget = min(4000, budget)
    t_cut = runs.set_index("run_id").best_t_max
    best_at, reach = {}, {}
    for group in dict.fromkeys(rows.group):
        s = stats[stats.group == group]
        ref = s[(s.sampler == "independent") & (s.budget == ref_budget)]["mean"]
        level = float(ref.iloc[0]) if len(ref) else float("nan")
        print(f"\n{group}  (mean ± sd over seeds; t_cut: mean cut time of the best clips; "
              f"reach: evaluations to independent's mean at {ref_budget}, {level:.4g})")
        print("  sampler        " + "".join(f"{'@' + str(b):>16}" for b in grid)
              + "   t_cut    reach")
        best_at[group], reach[group] = {}, {}
        for sampler in dict.fromkeys(s.sampler):
            ss = s[s.sampler == sampler].set_index("budget")
            cells = "".join(f"{ss.loc[b, 'mean']:>9.4f}±{ss.loc[b, 'std']:<6.4f}" for b in grid)
            n = bd.samples_to_reach(bd.mean_curve(rows, curves, group, sampler, budget), level)
            ids = rows[(rows.group == group) & (rows.sampler == sampler)].run_id.unique()
            print(f"  {sampler:<15}{cells} {t_cut.reindex(ids).mean():6.2f}s "
                  f"{n if n else '-':>8}")
            best_at[group][sampler] = round(float(ss.loc[ref_budget, "mean"]), 6)
            reach[group][sampler] = n
    return {"best_at_4000": best_at, "samples_to_independent": reach}


def _chained_reach(rows, reach: dict) -> dict:
    """Per sampler, the most evaluations any sweep step after the first needed to reach
    independent's mean (None if some step never did); empty without sweeps."""
    later = rows[rows.step > 0].group.unique()
    out = {}
    for sampler in rows.sampler.unique():
        needed = [reach[g].get(sampler) for g in later]
        if needed:
            out[sampler] = None if any(n is None for n in needed) else max(needed)
    return out


def _ratios(rows, ref_budget: int, default: str) -> dict:
    at = rows[rows.budget == ref_budget].groupby(["sampler", "group"])["best"].mean()

    def of(sampler: str) -> dict[str, float]:
        return at[sampler].to_dict() if sampler in at.index.get_level_values(0) else {}

    indep = of("independent")
    default_rows = of(default) or of(SINGLE_RUN_EQUIVALENT.get(default, default))
    out = {"default_vs_independent_at_4000": bd.geometric_mean_ratio(default_rows, indep),
           "cma_vs_independent_at_4000": bd.geometric_mean_ratio(of("cma"), indep)}
    return {k: (round(v, 4) if v == v else None) for k, v in out.items()}
