"""``python -m pipeline bench sampler``: samplers on synthetic sweeps, and their own cost.

For each synthetic landscape (Gaussian mixtures in 10-D and 170-D whose modes drift and
sharpen step by step, ``pipeline.samplers.landscapes``) and each sampler, one chain of runs over
the sweep's steps per seed; prints the best fitness after 250/500/1000/4000 evaluations
(mean ± standard deviation over the seeds) per landscape, step and sampler. Then the sampler's
own cost: microseconds per ask+tell with 4,000 samples stored, in 170-D (evaluation excluded;
the median over 20 batches).

``--real`` adds the same comparison on the physics problem (stand -> crouch, a short sweep of
sigma_J with the root goal off, as in the thesis's test case 3) with a small budget, and the
cost of one physics evaluation, so the sampler's cost can be read as a share of it.

Last line: one JSON object with ``ask_tell_us`` (the kd-tree sampler, ``sequential``),
``ask_tell_us_by_sampler``, ``sequential_vs_independent_at_500`` (mean over landscapes and
steps 1.. of the ratio of mean bests at 500 evaluations; step 0 is the same run for both) and
the per-step ratios; with ``--real`` also ``real_*`` keys.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import math
from dataclasses import dataclass, replace

import numpy as np

from pipeline.samplers import SAMPLER_NAMES, SamplerConfig, make_sampler, optimize
from pipeline.samplers.driver import Problem
from pipeline.samplers.landscapes import landscape_schedule

CHECKPOINTS = (250, 500, 1000, 4000)
COST_DIM = 170
COST_SAMPLES = 4000


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true",
                        help="smoke test: 2 seeds, 1000 evaluations, 3 steps")
    parser.add_argument("--seeds", type=int, default=None, help="seeds per sampler (default 10)")
    parser.add_argument("--budget", type=int, default=None,
                        help="evaluations per run (default 4000)")
    parser.add_argument("--steps", type=int, default=None, help="sweep steps (default 5)")
    parser.add_argument("--dims", default="10,170", help="landscape dimensions, comma-separated")
    parser.add_argument("--samplers", default=",".join(SAMPLER_NAMES),
                        help=f"comma-separated subset of {', '.join(SAMPLER_NAMES)}")
    parser.add_argument("--batch-size", type=int, default=32, help="evaluations per batch")
    parser.add_argument("--real", action="store_true",
                        help="also compare on the stand -> crouch physics problem (sigma_J sweep)")
    parser.add_argument("--real-budget", type=int, default=500,
                        help="evaluations per run on the physics problem (default 500)")
    parser.add_argument("--real-seeds", type=int, default=2,
                        help="seeds per sampler on the physics problem (default 2)")
    parser.add_argument("--real-sigma-j", default="200,110,20",
                        help="the sigma_J sweep of the physics problem (default 200,110,20)")


@dataclass(frozen=True)
class Settings:
    seeds: int
    budget: int
    steps: int
    dims: tuple[int, ...]
    samplers: tuple[str, ...]
    batch_size: int


def _settings(args: argparse.Namespace) -> Settings:
    quick = args.quick
    samplers = tuple(s.strip() for s in args.samplers.split(",") if s.strip())
    for name in samplers:
        make_sampler(name, 1, seed=0)  # raises ConfigError with the valid names
    return Settings(
        seeds=args.seeds or (2 if quick else 10),
        budget=args.budget or (1000 if quick else 4000),
        steps=args.steps or (3 if quick else 5),
        dims=tuple(int(d) for d in args.dims.split(",")),
        samplers=samplers,
        batch_size=args.batch_size,
    )


def run(args: argparse.Namespace) -> int:
    s = _settings(args)
    t0 = time.perf_counter()
    print(f"sampler benchmark: {s.seeds} seeds, {s.budget} evaluations per run, {s.steps} steps, "
          f"batch {s.batch_size}, config {SamplerConfig()}")
    curves: dict[tuple[str, str], np.ndarray] = {}
    labels = []
    for dim in s.dims:
        schedule = landscape_schedule(dim, s.steps, seed=dim)
        label = schedule[0].name
        labels.append(label)
        print(f"\n== {label}: sigma per step " + ", ".join(f"{p.sigma:.3f}" for p in schedule))
        for name in s.samplers:
            curves[label, name] = _chains(name, schedule, s)
        _print_table(label, curves, s)
    ratios = _ratios(curves, labels, s, at=500)
    costs = {name: _ask_tell_us(name) for name in s.samplers}
    print(f"\nask+tell cost, {COST_SAMPLES} samples stored, {COST_DIM}-D "
          "(us per sample, median of 20 batches): "
          + ", ".join(f"{k} {v:.0f}" for k, v in costs.items()))
    real = _real_section(args, s, costs) if args.real else {}
    summary = _summary(ratios, costs, s, time.perf_counter() - t0)
    summary.update(real)
    _print_targets(summary)
    print(json.dumps(summary, sort_keys=True))
    return 0


def _chains(name: str, schedule: list[Problem], s: Settings) -> np.ndarray:
    """(seeds, steps, budget) best-so-far curves: one chain over the schedule per seed."""
    out = np.empty((s.seeds, len(schedule), s.budget))
    for seed in range(s.seeds):
        sampler = make_sampler(name, schedule[0].dim, seed=np.random.SeedSequence([seed, 2024]))
        for step, problem in enumerate(schedule):
            sampler.begin_run(problem.initial_guess())
            result = optimize(problem, sampler, s.budget, batch_size=s.batch_size)
            out[seed, step] = result.best_so_far
    return out


def _at(curve: np.ndarray, n: int) -> np.ndarray:
    """Best after n evaluations (per leading index)."""
    return curve[..., min(n, curve.shape[-1]) - 1]


def _print_table(label: str, curves: dict, s: Settings) -> None:
    checks = [c for c in CHECKPOINTS if c < s.budget] + [s.budget]
    head = f"{'step':>4} {'sampler':<13}" + "".join(f"{'best@' + str(c):>22}" for c in checks)
    print(head)
    print("-" * len(head))
    for step in range(s.steps):
        for name in s.samplers:
            cells = []
            for c in checks:
                v = _at(curves[label, name][:, step], c)
                cells.append(f"{v.mean():>10.3e} ± {v.std():<9.2e}")
            print(f"{step:>4} {name:<13}" + "".join(f"{cell:>22}" for cell in cells))
        print()


def _ratios(curves: dict, labels: list[str], s: Settings, at: int) -> dict[str, float]:
    """sequential / independent mean best after ``at`` evaluations, per label and step >= 1."""
    out = {}
    if not {"sequential", "independent"} <= set(s.samplers):
        return out
    for label in labels:
        for step in range(1, s.steps):
            seq = _at(curves[label, "sequential"][:, step], at).mean()
            ind = _at(curves[label, "independent"][:, step], at).mean()
            out[f"{label}_step{step}"] = float(seq / ind) if ind > 0 else math.inf
    return out


def _ask_tell_us(name: str, n_blocks: int = 20) -> float:
    """Microseconds per ask+tell with ``COST_SAMPLES`` samples stored, evaluation excluded.

    The median over ``n_blocks`` batches of the per-sample time, so that a burst of load from
    other processes on a shared machine does not decide the number.
    """
    problem = landscape_schedule(COST_DIM, 1, seed=COST_DIM)[0]
    sampler = make_sampler(name, COST_DIM, seed=1)
    sampler.begin_run(problem.initial_guess())
    optimize(problem, sampler, COST_SAMPLES)
    per_sample = []
    for _ in range(n_blocks):
        t = time.perf_counter()
        X, _ = sampler.ask(min(32, sampler.max_ask()))
        spent = time.perf_counter() - t
        f = problem.evaluate_batch(X)
        t = time.perf_counter()
        sampler.tell(X, f)
        spent += time.perf_counter() - t
        per_sample.append(spent / len(X))
    return 1e6 * float(np.median(per_sample))


def _real_section(args: argparse.Namespace, s: Settings, costs: dict) -> dict:
    """The comparison on stand -> crouch over a sigma_J sweep (root goal off); ``real_*`` keys."""
    from pipeline.motion import ClipState, TransitionSpec, build_problem

    base = build_problem(TransitionSpec(source=ClipState("stand", 1.0),
                                        target=ClipState("crouch", 0.0)))
    values = [float(v) for v in args.real_sigma_j.split(",")]
    sigmas = base.sigmas.with_value("R", math.inf)  # thesis 10.1: no root goal in case 3
    schedule = [base.with_sigmas(sigmas.with_value("J", v)) for v in values]
    rs = replace(s, seeds=args.real_seeds, budget=args.real_budget, steps=len(values))
    eval_us = _eval_us(schedule[0])
    print(f"\n== stand-crouch ({base.dim}-D physics, sigma_R off): sigma_J per step "
          + ", ".join(f"{v:g}" for v in values)
          + f"; {rs.seeds} seeds, {rs.budget} evaluations per run; "
          f"{eval_us / 1e3:.1f} ms per evaluation")
    curves = {("stand-crouch", name): _chains(name, schedule, rs) for name in rs.samplers}
    _print_table("stand-crouch", curves, rs)
    at = min(500, rs.budget)
    ratios = _ratios(curves, ["stand-crouch"], rs, at=at)
    kd = costs.get("sequential", math.nan)
    print(f"sampler ask+tell / one physics evaluation: {kd / eval_us:.2%}")
    return {
        "real_eval_us": round(eval_us, 1),
        "real_ask_tell_share_of_eval": round(kd / eval_us, 5),
        "real_sequential_vs_independent_at": at,
        "real_sequential_vs_independent": round(float(np.mean(list(ratios.values()))), 4)
        if ratios else math.nan,
        "real_sequential_vs_independent_geomean": round(_geomean(ratios.values()), 4),
        "real_sequential_vs_independent_by_step": {k: round(v, 4) for k, v in ratios.items()},
        "real_best_at_end": {name: round(float(_at(curves["stand-crouch", name][:, -1],
                                                   rs.budget).mean()), 6)
                             for name in rs.samplers},
    }


def _eval_us(problem: Problem, n: int = 32) -> float:
    """Microseconds per physics evaluation (a batch of random samples and the initial guess)."""
    X = np.random.default_rng(0).random((n, problem.dim))
    X[0] = problem.initial_guess()
    problem.evaluate_batch(X[:2])  # warm-up
    t = time.perf_counter()
    problem.evaluate_batch(X)
    return 1e6 * (time.perf_counter() - t) / n


def _summary(ratios: dict, costs: dict, s: Settings, wall: float) -> dict:
    kd = costs.get("sequential", costs.get("independent", float("nan")))
    mean_ratio = float(np.mean(list(ratios.values()))) if ratios else float("nan")
    return {
        "ask_tell_us": round(kd, 1),
        "ask_tell_us_by_sampler": {k: round(v, 1) for k, v in costs.items()},
        "sequential_vs_independent_at_500": round(mean_ratio, 4),
        # the mean of ratios is dominated by the hardest step; the geometric mean is not
        "sequential_vs_independent_at_500_geomean": round(_geomean(ratios.values()), 4),
        "sequential_vs_independent_at_500_by_step": {k: round(v, 4) for k, v in ratios.items()},
        "seeds": s.seeds,
        "budget": s.budget,
        "steps": s.steps,
        "wall_s": round(wall, 1),
    }


def _geomean(values) -> float:
    v = np.asarray(list(values), dtype=np.float64)
    return float(np.exp(np.log(v).mean())) if v.size and np.all(v > 0) else math.nan


def _print_targets(summary: dict) -> None:
    cost_ok = summary["ask_tell_us"] <= 1000.0
    by_step = summary["sequential_vs_independent_at_500_by_step"]
    ahead = [k for k, v in by_step.items() if v > 1.0]
    print(f"target ask+tell <= 1000 us: {'met' if cost_ok else 'MISSED'} "
          f"({summary['ask_tell_us']:.0f} us)")
    print(f"target sequential ahead of independent at 500 after each step: "
          f"{'met' if by_step and len(ahead) == len(by_step) else 'MISSED'} "
          f"({len(ahead)}/{len(by_step)} steps)")
    sys.stdout.flush()
