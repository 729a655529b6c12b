"""``python -m pipeline bench eval``: what an evaluation costs on top of MuJoCo's own steps.

Builds the stand -> crouch problem, evaluates the initial guess and N random vectors through
``evaluate_batch`` (timed: splines, servo updates, recording, goals and the physics), then
replays exactly the same schedules in a plain ``mj_step`` loop on the same model in the same
process, timing only the ``mj_step`` calls (same states, contacts and warm starts, so the same
work), and prints the ratio. The replay must end in bit-identical states: a free check that
the batched simulation is the plain one.

These machines are noisy (the same work varies by +-30% from one minute to the next, and
shifts within a second), so the two sides are measured as pairs: every batch of vectors is
evaluated, then replayed bare, right after each other, for several rounds; each pair's ratio
sees nearly the same machine, and the reported ``overhead_ratio`` is the median of the pairs'
ratios (throughputs are from the fastest round of each side).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--samples", type=int, default=95,
                        help="random vectors (default 95: with the initial guess, 3 batches)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--batch", type=int, default=32, help="evaluations per batch")
    parser.add_argument("--rounds", type=int, default=5,
                        help="alternating timing rounds of each side (default 5)")
    parser.add_argument("--balance", action="store_true",
                        help="also time the balance feedback layer: the same vectors evaluated "
                             "with and without it, batch by batch, back to back")


def bare_step_seconds(problem, X: np.ndarray, rollouts=None) -> tuple[float, int, bool]:
    """Seconds inside mj_step replaying the schedules of X, steps taken, and whether every
    replay ended bit-identical to the batched rollout (``rollouts``, simulated if not given)."""
    import mujoco

    core = problem._core
    model = core.model
    data = mujoco.MjData(model)
    saved = model.actuator_forcerange.copy()
    spf = core.sim.steps_per_frame
    total, steps, identical = 0.0, 0, True
    rollouts = problem.simulate(X) if rollouts is None else rollouts
    try:
        for x, ro in zip(X, rollouts):
            sched = problem.schedule(x)
            n = (len(ro.times) - 1) * spf + 1
            mujoco.mj_resetData(model, data)
            data.qpos[:], data.qvel[:] = core.start.qpos, core.start.qvel
            for s in range(n):
                k = min(s, sched.n_steps - 1)
                data.ctrl[:] = sched.targets[k]
                model.actuator_forcerange[:, 0] = -sched.limits[k]
                model.actuator_forcerange[:, 1] = sched.limits[k]
                if s == n - 1:
                    identical &= bool(np.array_equal(data.qpos, ro.qpos[-1]))
                t0 = time.perf_counter()
                mujoco.mj_step(model, data)
                total += time.perf_counter() - t0
            steps += n
    finally:
        model.actuator_forcerange[:] = saved
    return total, steps, identical


def measure(problem, X: np.ndarray, rounds: int, batch: int) -> dict:
    """``rounds`` rounds over the batches of X; in each, every batch is timed through
    ``evaluate_batch`` and then through the bare replay, back to back."""
    chunks = [X[lo:lo + batch] for lo in range(0, len(X), batch)]
    refs = [problem.simulate(c) for c in chunks]  # the replay's bit-identity reference
    eval_s = np.zeros((max(rounds, 1), len(chunks)))
    bare_s = np.zeros_like(eval_s)
    identical, steps, results = True, 0, []
    for r in range(len(eval_s)):
        steps, results = 0, []
        for c, (chunk, ref) in enumerate(zip(chunks, refs)):
            t0 = time.perf_counter()
            results += problem.evaluate_batch(chunk)
            eval_s[r, c] = time.perf_counter() - t0
            bare_s[r, c], n, same = bare_step_seconds(problem, chunk, ref)
            steps, identical = steps + n, identical and same
    return {"eval_s": eval_s, "bare_s": bare_s, "steps": steps, "identical": identical,
            "fitness": np.array([res.fitness for res in results])}


def measure_layer(off, on, X: np.ndarray, rounds: int, batch: int) -> dict:
    """Seconds of ``evaluate_batch`` per batch of X without (``off``) and with (``on``) the
    balance layer, timed back to back in each of ``rounds`` rounds."""
    chunks = [X[lo:lo + batch] for lo in range(0, len(X), batch)]
    t = np.zeros((2, max(rounds, 1), len(chunks)))
    for r in range(t.shape[1]):
        for c, chunk in enumerate(chunks):
            for side, problem in enumerate((off, on)):
                t0 = time.perf_counter()
                problem.evaluate_batch(chunk)
                t[side, r, c] = time.perf_counter() - t0
    return {"off_s": t[0], "on_s": t[1]}


def _print_layer(problem, X: np.ndarray, args: argparse.Namespace) -> dict:
    """The layer's cost twice: with zero gains (the same motion as without it: the pure cost of
    computing and writing the corrections) and with the default gains (that plus the different
    motion it makes, e.g. other contacts)."""
    from dataclasses import replace

    from pipeline.motion import build_problem
    from pipeline.motion.balance import BalanceGains

    out = {}
    zero = BalanceGains(step_d=0, step_v=0, ankle_d=0, ankle_v=0, torso=0)
    for label, gains in (("zero gains", zero), ("default gains", BalanceGains())):
        on = build_problem(replace(problem.spec, balance=gains), capacity=args.batch)
        on.evaluate_batch(X[: min(4, len(X))])
        m = measure_layer(problem, on, X, args.rounds, args.batch)
        pairs = (m["on_s"] / m["off_s"]).ravel()
        key = label.split()[0]
        out[f"balance_{key}_ratio"] = float(np.median(pairs))
        print(f"balance layer, {label}: with / without (median of {len(pairs)} back-to-back "
              f"batch pairs, quartiles {np.percentile(pairs, 25):.3f}-"
              f"{np.percentile(pairs, 75):.3f}): {out[f'balance_{key}_ratio']:.3f}")
    return out


def run(args: argparse.Namespace) -> int:
    from pipeline.motion import ClipState, TransitionSpec, build_problem

    problem = build_problem(TransitionSpec(source=ClipState("stand", 1.0),
                                           target=ClipState("crouch", 0.0)),
                            capacity=args.batch)
    rng = np.random.default_rng(args.seed)
    X = np.vstack([problem.initial_guess()[None], rng.random((args.samples, problem.dim))])
    problem.evaluate_batch(X[: min(4, len(X))])  # warm up caches and code paths
    m = measure(problem, X, args.rounds, args.batch)
    pairs = (m["eval_s"] / m["bare_s"]).ravel()
    eval_s, bare_s = m["eval_s"].sum(axis=1).min(), m["bare_s"].sum(axis=1).min()
    steps, fit = m["steps"], m["fitness"]
    out = {
        "eval_per_s": len(X) / eval_s,
        "steps_per_s": steps / eval_s,
        "bare_steps_per_s": steps / bare_s,
        "overhead_ratio": float(np.median(pairs)),
        "initial_guess_fitness": float(fit[0]),
        "best_random_fitness": float(fit[1:].max()) if len(fit) > 1 else float("nan"),
    }
    per_round = m["eval_s"].sum(axis=1) / m["bare_s"].sum(axis=1)
    print(f"stand -> crouch, D = {problem.dim}, timestep {problem._core.model.opt.timestep:.5f} s,"
          f" {problem._core.sim.steps_per_frame} steps per goal frame")
    print(f"evaluations: {len(X)} ({steps} physics steps), fastest of {len(per_round)} rounds "
          f"in {eval_s:.2f} s")
    print(f"  {out['eval_per_s']:.1f} evaluations/s, {out['steps_per_s']:.0f} steps/s")
    print(f"bare mj_step on the same schedules: {out['bare_steps_per_s']:.0f} steps/s")
    print(f"round by round (evaluation / bare): {' '.join(f'{r:.3f}' for r in per_round)}")
    print(f"overhead ratio (median of {len(pairs)} back-to-back batch pairs, quartiles "
          f"{np.percentile(pairs, 25):.3f}-{np.percentile(pairs, 75):.3f}): "
          f"{out['overhead_ratio']:.3f} (target <= 1.15)")
    print(f"replay bit-identical to the batched rollouts: {m['identical']}")
    print(f"initial guess fitness {out['initial_guess_fitness']:.4f}, "
          f"best random {out['best_random_fitness']:.4f}")
    if args.balance:
        out.update(_print_layer(problem, X, args))
    print(json.dumps({k: round(v, 6) for k, v in out.items()}))
    return 0 if m["identical"] else 1
