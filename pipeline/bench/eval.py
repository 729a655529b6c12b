"""``python -m pipeline bench eval``: what an evaluation costs on top of MuJoCo's own steps.

Builds the stand -> crouch problem, evaluates the initial guess and N random vectors through
``evaluate_batch`` (timed: splines, servo updates, recording, goals and the physics), then
replays exactly the same schedules in a plain ``mj_step`` loop on the same model in the same
process, timing only the ``mj_step`` calls (same states, contacts and warm starts, so the same
work), and prints the ratio. The replay must end in bit-identical states: a free check that
the batched simulation is the plain one.

These machines are noisy (the same work varies by +-30% from one second to the next), so the
two sides are measured in alternating rounds on the same vectors and each side keeps its
fastest round, as ``timeit`` does: noise only ever adds time, so the minimum is the closest
estimate of each side's own cost, and alternating exposes both to the same machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--samples", type=int, default=96, help="random vectors (default 96)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--batch", type=int, default=32, help="evaluations per batch")
    parser.add_argument("--rounds", type=int, default=5,
                        help="alternating timing rounds of each side (default 5)")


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


def measure(problem, X: np.ndarray, rounds: int) -> dict:
    """Alternate ``rounds`` timed ``evaluate_batch(X)`` calls with bare replays of X."""
    rollouts = problem.simulate(X)  # the reference for the replay's bit-identity check
    eval_s, bare_s, identical, results, steps = [], [], True, None, 0
    for _ in range(max(rounds, 1)):
        t0 = time.perf_counter()
        results = problem.evaluate_batch(X)
        eval_s.append(time.perf_counter() - t0)
        b, steps, same = bare_step_seconds(problem, X, rollouts)
        bare_s.append(b)
        identical &= same
    return {"eval_s": eval_s, "bare_s": bare_s, "steps": steps, "identical": identical,
            "fitness": np.array([r.fitness for r in results])}


def run(args: argparse.Namespace) -> int:
    from pipeline.motion import ClipState, TransitionSpec, build_problem

    problem = build_problem(TransitionSpec(source=ClipState("stand", 1.0),
                                           target=ClipState("crouch", 0.0)),
                            capacity=args.batch)
    rng = np.random.default_rng(args.seed)
    X = np.vstack([problem.initial_guess()[None], rng.random((args.samples, problem.dim))])
    problem.evaluate_batch(X[: min(4, len(X))])  # warm up caches and code paths
    m = measure(problem, X, args.rounds)
    eval_s, bare_s, steps, fit = min(m["eval_s"]), min(m["bare_s"]), m["steps"], m["fitness"]
    out = {
        "eval_per_s": len(X) / eval_s,
        "steps_per_s": steps / eval_s,
        "bare_steps_per_s": steps / bare_s,
        "overhead_ratio": eval_s / bare_s,
        "initial_guess_fitness": float(fit[0]),
        "best_random_fitness": float(fit[1:].max()) if len(fit) > 1 else float("nan"),
    }
    per_round = [e / b for e, b in zip(m["eval_s"], m["bare_s"])]
    print(f"stand -> crouch, D = {problem.dim}, timestep {problem._core.model.opt.timestep:.5f} s,"
          f" {problem._core.sim.steps_per_frame} steps per goal frame")
    print(f"evaluations: {len(X)} ({steps} physics steps), fastest of {len(per_round)} rounds "
          f"in {eval_s:.2f} s")
    print(f"  {out['eval_per_s']:.1f} evaluations/s, {out['steps_per_s']:.0f} steps/s")
    print(f"bare mj_step on the same schedules: {out['bare_steps_per_s']:.0f} steps/s")
    print(f"round by round (evaluation / bare): {' '.join(f'{r:.3f}' for r in per_round)}; "
          f"median {statistics.median(per_round):.3f}")
    print(f"overhead ratio (fastest evaluation / fastest bare): {out['overhead_ratio']:.3f} "
          "(target <= 1.15)")
    print(f"replay bit-identical to the batched rollouts: {m['identical']}")
    print(f"initial guess fitness {out['initial_guess_fitness']:.4f}, "
          f"best random {out['best_random_fitness']:.4f}")
    print(json.dumps({k: round(v, 6) for k, v in out.items()}))
    return 0 if m["identical"] else 1
