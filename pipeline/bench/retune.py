"""``python -m pipeline bench retune``: how much a warm re-tuning saves (docs/manifest.md,
re-tuning).

The thesis's promise, measured through the real pipeline: a finished stand -> crouch run
(``manifests/bench-retune.toml``: one footstep forward, sigma_J = 200), then the manifest
edited twice, separately: sigma_J 200 -> 65, and footsteps 1 -> 2. Each edit is re-run into its
own copy of the finished run directory twice: **warm** (the new chain starts from the sampler
state the finished run ended with, ``pipeline.runner.warmstart``) and **cold**
(``warm_start = false``: the sampler starts fresh, as a new run would). Every phase runs
``--seeds`` repeats of ``--budget`` evaluations with the chained sampler ``--sampler``
(``cma-warm``, the chained CMA-ES, by default; ``sequential`` is the thesis's kd-tree one).

Printed per edit: the cold runs' mean best after the budget (the level to reach), the warm
runs' mean best after 250/500/budget evaluations, and the evaluations the warm and the cold
mean best-so-far curves need to reach that level. Directories
``<out>/<budget>x<seeds>-<sampler>/{base,sigma_J-warm,sigma_J-cold,footsteps-warm,
footsteps-cold}`` are run directories, so an interrupted bench resumes. Last line: one JSON
object, ``{"warm_samples_to_cold_best": {"sigma_J": N, "footsteps": N}, ...}`` (null where the
warm curve never reaches the level within the budget).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import time
from pathlib import Path

import numpy as np

from pipeline.bench import budgets as bd
from pipeline.bench.progress import progress_printer
from pipeline.paths import manifests_dir

EDITS = ("sigma_J", "footsteps")
QUICK = {"samples": 64, "random_samples": 16}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sampler", default="cma-warm",
                        help="a chained sampler: cma-warm (default), sequential, restart-best")
    parser.add_argument("--seeds", type=int, default=None, help="repeats per phase (default 5)")
    parser.add_argument("--budget", type=int, default=None,
                        help="evaluations per run (default 4000)")
    parser.add_argument("--quick", action="store_true",
                        help="smoke test: 2 seeds, 64 evaluations (the numbers mean nothing)")
    parser.add_argument("--out", default=None,
                        help="parent of the run directories (default runs/bench-retune)")
    parser.add_argument("--workers", type=int, default=None, help="Ray CPUs (default: all)")


def base_manifest(args: argparse.Namespace):
    """The finished run's manifest with the bench's sampler, seeds and budget."""
    from pipeline.errors import ConfigError
    from pipeline.manifest import CHAINED_SAMPLERS, load_manifest

    if args.sampler not in CHAINED_SAMPLERS:
        raise ConfigError(f"expected a chained sampler ({', '.join(CHAINED_SAMPLERS)}), got "
                          f"{args.sampler!r}: only those carry a state into a re-run",
                          field="--sampler")
    m = load_manifest(manifests_dir() / "bench-retune.toml")
    budget = args.budget or (QUICK["samples"] if args.quick else 4000)
    random = min(QUICK["random_samples"], budget // 4) if args.quick else \
        min(m.transitions[0].settings.random_samples, budget)
    tr = tuple(dataclasses.replace(t, settings=dataclasses.replace(
        t.settings, samples=budget, random_samples=random)) for t in m.transitions)
    seeds = args.seeds or (2 if args.quick else 5)
    return dataclasses.replace(m, transitions=tr, samplers=(args.sampler,), repeats=seeds)


def edited(manifest, edit: str, *, warm: bool):
    """The manifest after one edit (``EDITS``); ``warm = False`` sets ``warm_start = false``."""
    def change(t):
        if edit == "sigma_J":
            t = dataclasses.replace(t, settings=dataclasses.replace(
                t.settings, sigmas=t.settings.sigmas.with_value("J", 65.0)))
        else:
            t = dataclasses.replace(t, root_offset=(2 * manifest.footstep, t.root_offset[1]))
        return dataclasses.replace(t, warm_start=warm)

    return dataclasses.replace(manifest, transitions=tuple(change(t)
                                                           for t in manifest.transitions))


def _copy_of(base: Path, target: Path) -> Path:
    """``target`` as a copy of the finished ``base`` (made once; a later call resumes it)."""
    if not target.exists():
        tmp = target.with_name(target.name + ".copying")
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.copytree(base, tmp)
        tmp.rename(target)
    return target


def mean_curve(run_dir: Path, budget: int) -> tuple[np.ndarray, list[str]]:
    """(budget,) mean over the directory's current runs of best-so-far, and their warm_from."""
    from pipeline.store import load_curves, load_runs

    runs = load_runs(run_dir)
    by_run = bd.best_curves(load_curves(run_dir, run_ids=list(runs.run_id)))
    stack = []
    for run_id in runs.run_id:
        c = by_run.get(str(run_id), np.zeros(1))
        padded = np.full(budget, c[-1] if len(c) else 0.0)
        padded[: min(budget, len(c))] = c[:budget]
        stack.append(padded)
    return np.mean(stack, axis=0), [str(w or "") for w in runs.warm_from]


def run(args: argparse.Namespace) -> int:
    from pipeline.runner import run_manifest
    from pipeline.runner.cluster import ray_session

    base_m = base_manifest(args)
    budget, seeds = base_m.transitions[0].settings.samples, base_m.repeats
    parent = Path(args.out or ("runs/bench-retune" + ("-quick" if args.quick else "")))
    root = parent / f"{budget}x{seeds}-{args.sampler}"
    print(f"bench retune: stand-crouch, {args.sampler}, {seeds} seeds x {budget} evaluations "
          f"per phase, 5 phases -> {root}", flush=True)
    t0, evaluations, curves, sources = time.monotonic(), 0, {}, {}
    with ray_session(workers=args.workers):
        phases = [("base", base_m, None)] + [
            (f"{e}-{kind}", edited(base_m, e, warm=kind == "warm"), e)
            for e in EDITS for kind in ("warm", "cold")]
        for name, manifest, edit in phases:
            out = root / name if edit is None else _copy_of(root / "base", root / name)
            summary = run_manifest(manifest, out, progress_fn=progress_printer(name, every_s=60.0))
            evaluations += summary.evaluations
            if summary.interrupted or summary.runs_failed:
                print(f"{name}: {summary.runs_failed} run(s) failed or interrupted; run the "
                      "same command again to resume")
                return 1
            curves[name], sources[name] = mean_curve(out, budget)
            print(f"  {name}: {summary.runs_done} run(s) done, {summary.runs_skipped} already "
                  f"done; mean best {curves[name][-1]:.4f}", flush=True)
    return _report(curves, sources, budget, seeds, args.sampler, evaluations,
                   time.monotonic() - t0, root)


def _report(curves, sources, budget, seeds, sampler, evaluations, wall, root) -> int:
    marks = tuple(b for b in (250, 500) if b < budget) + (budget,)
    print(f"\nbase (sigma_J = 200, 1 footstep): mean best {curves['base'][-1]:.4f} after "
          f"{budget}")
    print(f"{'edit':<22}{'cold @' + str(budget):>12}" + "".join(f"{'warm @' + str(b):>12}"
                                                               for b in marks)
          + f"{'warm reach':>12}{'cold reach':>12}")
    result = {"warm_samples_to_cold_best": {}, "cold_samples_to_cold_best": {},
              "cold_best": {}, "warm_best": {}, "warm_best_at_500": {}}
    ok = True
    for edit, label in (("sigma_J", "sigma_J 200 -> 65"), ("footsteps", "footsteps 1 -> 2")):
        warm, cold = curves[f"{edit}-warm"], curves[f"{edit}-cold"]
        level = float(cold[-1])
        reach_w, reach_c = bd.samples_to_reach(warm, level), bd.samples_to_reach(cold, level)
        ok &= all(sources[f"{edit}-warm"]) and not any(sources[f"{edit}-cold"])
        print(f"{label:<22}{level:>12.4f}" + "".join(f"{bd.best_at(warm, b):>12.4f}"
                                                     for b in marks)
              + f"{reach_w if reach_w else 'never':>12}{reach_c if reach_c else '-':>12}")
        result["warm_samples_to_cold_best"][edit] = reach_w
        result["cold_samples_to_cold_best"][edit] = reach_c
        result["cold_best"][edit] = round(level, 6)
        result["warm_best"][edit] = round(float(warm[-1]), 6)
        result["warm_best_at_500"][edit] = round(bd.best_at(warm, 500), 6)
    if not ok:
        print("warning: a warm phase did not start warm (or a cold one did): see warm_from")
    result.update(sampler=sampler, seeds=seeds, budget=budget, evaluations=int(evaluations),
                  wall_s=round(wall, 1), run_dir=str(root), warm_started=bool(ok))
    print(json.dumps(result))
    return 0 if ok else 1
