"""Quick probes for transitions out of moving clips (issue 13): what the initial guess does,
and what a few hundred uniform samples find, on a transition given on the command line.

    python benchmarks/probe_moving.py --from walk --from-at 0.8 --to crouch --samples 256

Prints the initial guess's fitness, goal parts, cut time, whether it fell (pipeline.motion.falls)
and its hips height over time; the hard cut; then, of N uniform samples, the fall rate, the best
fitness and the best's cut time and fall. Not a test: numbers to quote in the issue.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from pipeline.motion import ClipState, Sigmas, TransitionSpec, build_problem
from pipeline.motion.balance import BalanceGains
from pipeline.motion.falls import rollout_fall


def spec_of(a) -> TransitionSpec:
    sig = Sigmas(R=math.inf if a.root_off else 0.2, J=a.sigma_J)
    return TransitionSpec(source=ClipState(a.source, a.from_at), target=ClipState(a.target, a.to_at),
                          root_offset=(a.forward, 0.0), sigmas=sig, control_points=a.K,
                          min_duration=a.min_duration, **extra(a))


def extra(a) -> dict:
    if not a.balance:
        return {}
    if a.balance == "on":
        return {"balance": BalanceGains()}
    names = BalanceGains.NAMES
    return {"balance": BalanceGains(**dict(zip(names, map(float, a.balance.split(",")))))}


def describe(problem, x, label: str) -> None:
    ro = problem.simulate(np.asarray(x)[None])[0]
    r = problem.score(ro)
    fall = rollout_fall(problem, ro, r.i_max if r.ok else None)
    hips = ro.body_pos[:, 0, 2]
    every = max(1, int(round(0.1 / problem.frame_dt)))
    print(f"{label}: f = {r.fitness:.3g} ({r.status}) cut t = {r.t_max:.3f} s, f_E {r.f_E:.3g}, "
          f"mu_P {r.mu_P:.4f} mu_R {r.mu_R:.4f} mu_V {r.mu_V:.4f} mu_J {r.mu_J:.4g}")
    print(f"  fell: {fall.fell} {fall.reason}; hips every 0.1 s: "
          + " ".join(f"{h:.2f}" for h in hips[::every]))


def guess_x(p, a) -> np.ndarray:
    if not a.guess:
        return p.initial_guess()
    from pipeline.clips import load_clip
    from pipeline.motion.guesses import CrossfadeGuess, crossfade_controls

    g = CrossfadeGuess(*map(float, a.guess.split(",")))
    src, tgt = load_clip(a.source, rig="humanoid30"), load_clip(a.target, rig="humanoid30")
    return p.space.encode(crossfade_controls(p.space, src, a.from_at, tgt, a.to_at, g))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--from", dest="source", default="walk")
    ap.add_argument("--from-at", type=float, default=0.8)
    ap.add_argument("--to", dest="target", default="crouch")
    ap.add_argument("--to-at", type=float, default=0.0)
    ap.add_argument("--forward", type=float, default=0.0, help="root offset forward, m")
    ap.add_argument("--root-off", action="store_true", help="switch the root goal off")
    ap.add_argument("--sigma-J", type=float, default=100.0)
    ap.add_argument("-K", type=int, default=5)
    ap.add_argument("--min-duration", type=float, default=0.3)
    ap.add_argument("--samples", type=int, default=256)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--guess", default="", help="delay,blend,lead,torque of a crossfade guess "
                    "(pipeline.motion.guesses); empty: the thesis's guess")
    ap.add_argument("--balance", default="", help="'on' (default gains) or step_d,step_v,"
                    "ankle_d,ankle_v,torso[,limit]; empty: off")
    a = ap.parse_args()
    p = build_problem(spec_of(a))
    print(f"{a.source}@{a.from_at} -> {a.target}@{a.to_at}, forward {a.forward} m, root goal "
          f"{'off' if a.root_off else 'on'}, sJ {a.sigma_J}, K {a.K}, balance "
          f"{p.spec.balance or 'off'}")
    print(f"hard cut f = {p.hard_cut().fitness:.3g}")
    describe(p, guess_x(p, a), "initial guess")
    X = np.random.default_rng(a.seed).random((a.samples, p.dim))
    rollouts = p.simulate(X)
    res = [p.score(ro) for ro in rollouts]
    falls = [rollout_fall(p, ro, r.i_max if r.ok else None).fell for ro, r in zip(rollouts, res)]
    fit = np.array([r.fitness for r in res])
    b = int(np.argmax(fit))
    print(f"{a.samples} uniform samples: {np.mean(falls):.0%} fall, "
          f"{np.mean([not r.ok for r in res]):.0%} invalid/too short, best f = {fit[b]:.3g}")
    describe(p, X[b], "best uniform sample")


if __name__ == "__main__":
    main()
