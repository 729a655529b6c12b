"""``python -m pipeline evaluate --from stand --to crouch``: one transition's initial guess.

Prints the fitness of the initial guess and each goal part. Only deterministic values (no
timings), so two runs print the same text.
"""

from __future__ import annotations

import argparse
import math

from pipeline import defaults as policy
from pipeline.motion.spec import Sigmas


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
    parser.add_argument("--control-points", type=int, default=policy.CONTROL_POINTS,
                        help=f"K, the control points (default {policy.CONTROL_POINTS})")
    parser.add_argument("--min-duration", type=float, default=None, metavar="S",
                        help=f"shortest transition, s: the cut is searched from there on "
                             f"(default {policy.MIN_DURATION:g}; 0 = the thesis's cut over every "
                             f"frame)")
    units = policy.SIGMA_UNITS
    for name in Sigmas.NAMES:
        what = " (the optional foot-slip goal)" if name in Sigmas.OPTIONAL else ""
        parser.add_argument(f"--sigma-{name}", type=float, default=None,
                            help=f"sigma_{name}{', ' + units[name] if units[name] else ''}{what}; "
                                 f"inf switches the goal off (default {_sigma_default(name)})")
    parser.add_argument("--balance", choices=(policy.AUTO, "on", "off"), default=policy.AUTO,
                        help=f"the balance feedback layer (default {policy.auto_text('balance')}"
                             f"; docs/moving.md)")
    parser.add_argument("--guess", choices=(policy.AUTO, "thesis", "crossfade"),
                        default=policy.AUTO,
                        help=f"the initial guess (default {policy.auto_text('guess')})")
    parser.add_argument("--tail", choices=(policy.AUTO, "on", "off"), default=policy.AUTO,
                        help=f"the tracked tail into the target clip (default "
                             f"{policy.auto_text('tail')})")
    parser.add_argument("--strength", type=float, default=None, metavar="X",
                        help=f"the torque limits' bound, x the rig's torque_max (default "
                             f"{policy.auto_text('strength')})")


def _sigma_default(name: str) -> str:
    """A sigma's default for help: the policy's value, or what "auto" gives per case."""
    if name in policy.AUTO_SIGMAS:
        return policy.auto_text(f"sigma.{name}")
    return policy.format_value(f"sigma.{name}", getattr(policy.BASE_SIGMAS, name))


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
    from pipeline.motion import ClipState, TransitionSpec, build_problem

    if not 1 <= args.control_points <= MAX_CONTROL_POINTS:
        raise ConfigError(f"expected 1 .. {MAX_CONTROL_POINTS}, got {args.control_points}",
                          field="--control-points")
    if args.strength is not None:
        from pipeline.motion.spec import check_strength

        try:
            check_strength(args.strength)
        except ConfigError as exc:
            raise ConfigError(exc.message, field="--strength") from None
    source = _clip(args.source, args.rig, "--from")
    _clip(args.target, args.rig, "--to")
    at = args.from_at
    if at is None:
        at = min(1.0, source.duration)
    spec = TransitionSpec(source=ClipState(args.source, at), target=ClipState(args.target,
                          args.to_at), rig=args.rig, root_offset=tuple(args.offset),
                          heading=args.heading, control_points=args.control_points,
                          min_duration=(policy.MIN_DURATION if args.min_duration is None
                                        else args.min_duration))
    spec, why = _motion_settings(spec, args)
    sigmas = spec.sigmas
    problem = build_problem(spec)
    r = problem.evaluate(problem.initial_guess())
    print(f"transition {args.source}@{at:g}s -> {args.target}@{args.to_at:g}s on {args.rig}, "
          f"K = {spec.control_points}, D = {problem.dim}")
    print(f"sigmas: P={_f(sigmas.P)} m, R={_f(sigmas.R)} m, V={_f(sigmas.V)} m/s, "
          f"J={_f(sigmas.J)} m/s^3, D={_f(sigmas.D)}")
    print(f"defaults for {why.motion.why(args.source, args.target)}")
    print(f"balance layer {'on' if spec.balance else 'off'}, initial guess "
          f"{'crossfade' if spec.guess else 'thesis'}, tracked tail "
          f"{policy.format_value('tail', spec.tail)}, strength "
          f"{policy.format_value('strength', spec.strength)}")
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
    """The spec with the sigmas, --balance, --guess, --tail and --strength resolved by the
    defaults policy (``pipeline.defaults``: an option left unset is "auto"), and why
    (``Resolved``)."""
    from pipeline.motion.balance import BalanceGains
    from pipeline.motion.guesses import CrossfadeGuess
    from pipeline.motion.tail import TrackedTail

    sigmas = {n: getattr(args, f"sigma_{n}") for n in Sigmas.NAMES}
    return policy.resolve_spec(
        spec, sigmas={n: policy.AUTO if v is None else v for n, v in sigmas.items()},
        balance={"on": BalanceGains(), "off": None}.get(args.balance, policy.AUTO),
        guess={"crossfade": CrossfadeGuess(), "thesis": None}.get(args.guess, policy.AUTO),
        tail={"on": TrackedTail(), "off": None}.get(args.tail, policy.AUTO),
        strength=policy.AUTO if args.strength is None else args.strength)


def _f(v: float) -> str:
    return "off" if math.isinf(v) else f"{v:g}"
