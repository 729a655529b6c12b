"""``python -m pipeline evaluate --from stand --to crouch``: one transition's initial guess.

Prints the fitness of the initial guess and each goal part. Only deterministic values (no
timings), so two runs print the same text.
"""

from __future__ import annotations

import argparse
import math


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--from", dest="source", default="stand",
                        help="source clip: built-in name or file (default stand)")
    parser.add_argument("--from-at", type=float, default=None,
                        help="leave time in the source clip, s (default: 1.0, or 0 if shorter)")
    parser.add_argument("--to", dest="target", default="crouch",
                        help="target clip: built-in name or file (default crouch)")
    parser.add_argument("--to-at", type=float, default=0.0, help="enter time in the target, s")
    parser.add_argument("--rig", default="humanoid30")
    parser.add_argument("--offset", type=float, nargs=2, default=(0.0, 0.0),
                        metavar=("FWD", "LEFT"), help="root offset of the goal, m")
    parser.add_argument("--heading", type=float, default=0.0, help="goal heading change, deg")
    parser.add_argument("--control-points", type=int, default=5)
    parser.add_argument("--min-duration", type=float, default=None, metavar="S",
                        help="shortest transition, s: the cut is searched from there on "
                             "(default 0.3; 0 = the thesis's cut over every frame)")
    for name, default in (("R", 0.2), ("V", 0.4), ("D", 1.0)):
        parser.add_argument(f"--sigma-{name}", type=float, default=default,
                            help=f"sigma_{name} (inf switches the goal off; default {default})")
    parser.add_argument("--sigma-P", type=float, default=None,
                        help="sigma_P, m (default auto: 0.05 out of a moving state into a "
                             "still one, else 0.2)")
    parser.add_argument("--sigma-J", type=float, default=None,
                        help="sigma_J (default auto: 100, or 1000 for a moving transition)")
    parser.add_argument("--balance", choices=("auto", "on", "off"), default="auto",
                        help="the balance feedback layer (default auto: on for a moving "
                             "transition; docs/moving.md)")
    parser.add_argument("--guess", choices=("auto", "thesis", "crossfade"), default="auto",
                        help="the initial guess (default auto: the crossfade for a moving "
                             "transition)")
    parser.add_argument("--sigma-S", type=float, default=None,
                        help="sigma_S, m/s: the optional foot-slip goal (default auto: 0.3 out "
                             "of a moving state into a still one, else off; inf: off)")


def _clip(ref: str, rig: str, option: str):
    """The clip ``ref`` names; its errors name the option (``--from``, ``--to``) too."""
    from pipeline.clips import load_clip
    from pipeline.errors import ConfigError

    try:
        return load_clip(ref, rig=rig)
    except ConfigError as exc:
        where = f"{exc.source}: " if exc.source else ""
        raise ConfigError(where + exc.message, field=option) from None


def run(args: argparse.Namespace) -> int:
    from pipeline.errors import ConfigError
    from pipeline.limits import MAX_CONTROL_POINTS
    from pipeline.motion import ClipState, Sigmas, TransitionSpec, build_problem

    if not 1 <= args.control_points <= MAX_CONTROL_POINTS:
        raise ConfigError(f"expected 1 .. {MAX_CONTROL_POINTS}, got {args.control_points}",
                          field="--control-points")
    source = _clip(args.source, args.rig, "--from")
    _clip(args.target, args.rig, "--to")
    at = args.from_at
    if at is None:
        at = min(1.0, source.duration)
    sigmas = Sigmas(R=args.sigma_R, V=args.sigma_V, D=args.sigma_D)
    spec = TransitionSpec(source=ClipState(args.source, at), target=ClipState(args.target,
                          args.to_at), rig=args.rig, root_offset=tuple(args.offset),
                          heading=args.heading, sigmas=sigmas,
                          control_points=args.control_points,
                          **({} if args.min_duration is None else
                             {"min_duration": args.min_duration}))
    spec = _motion_settings(spec, args)
    sigmas = spec.sigmas
    problem = build_problem(spec)
    r = problem.evaluate(problem.initial_guess())
    print(f"transition {args.source}@{at:g}s -> {args.target}@{args.to_at:g}s on {args.rig}, "
          f"K = {spec.control_points}, D = {problem.dim}")
    print(f"sigmas: P={_f(sigmas.P)} m, R={_f(sigmas.R)} m, V={_f(sigmas.V)} m/s, "
          f"J={_f(sigmas.J)} m/s^3, D={_f(sigmas.D)}")
    print(f"balance layer {'on' if spec.balance else 'off'}, initial guess "
          f"{'crossfade' if spec.guess else 'thesis'}")
    print(f"initial guess fitness f = {r.fitness:.6f}  ({r.status}{': ' + r.reason if r.reason else ''})")
    print(f"hard cut fitness      f = {problem.hard_cut().fitness:.6f}  (the start state as the "
          f"cut; a run must beat it; cuts searched from t = {spec.min_duration:g} s)")
    if r.ok:
        rows = [
            ("cut frame i_max", f"{r.i_max}", f"t = {r.t_max:.4f} s"),
            ("pose fitness f_Emax", f"{r.f_E:.6f}", "eq. 8.6-8.8"),
            ("joint position error mu_P", f"{r.mu_P:.6f}", "m^2"),
            ("root position error mu_R", f"{r.mu_R:.6f}", "m^2"),
            ("velocity error mu_V", f"{r.mu_V:.6f}", "(m/s)^2"),
            ("mean squared jerk mu_J", f"{r.mu_J:.3f}", f"(m/s^3)^2, factor "
             f"{math.exp(-0.5 * r.mu_J / sigmas.J ** 2):.6f}"),
            ("vital collisions mu_D", f"{r.mu_D:.3f}", f"factor {math.exp(-0.5 * r.mu_D / sigmas.D ** 2):.6f}"),
        ]
        if math.isfinite(sigmas.S):
            rows.append(("foot slip mu_S (optional)", f"{r.mu_S:.6f}", f"(m/s)^2, factor "
                         f"{math.exp(-0.5 * r.mu_S / sigmas.S ** 2):.6f}"))
        for name, value, note in rows:
            print(f"  {name:28s} {value:>14s}  {note}")
    return 0


def _motion_settings(spec, args: argparse.Namespace):
    """The spec with --balance, --guess, --sigma-J, --sigma-P and --sigma-S applied ("auto":
    pipeline.motion.moving)."""
    from dataclasses import replace

    from pipeline.motion.balance import BalanceGains
    from pipeline.motion.guesses import CrossfadeGuess
    from pipeline.motion.moving import defaults_for

    d = defaults_for(spec)
    balance = {"auto": d.balance, "on": BalanceGains(), "off": None}[args.balance]
    guess = {"auto": d.guess, "crossfade": CrossfadeGuess(), "thesis": None}[args.guess]
    j = d.sigma_J if args.sigma_J is None else args.sigma_J
    p = d.sigma_P if args.sigma_P is None else args.sigma_P
    s = d.sigma_S if args.sigma_S is None else args.sigma_S
    return replace(spec, balance=balance, guess=guess, sigmas=spec.sigmas.with_value(
        "J", j).with_value("P", p).with_value("S", s))


def _f(v: float) -> str:
    return "off" if math.isinf(v) else f"{v:g}"
