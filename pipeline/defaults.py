"""The defaults policy: what a transition gets when the manifest says nothing.

Everything a transition runs with by default lives here, and ``resolve`` is the one function
that turns "auto" into values: the manifest reader calls it for every transition
(``pipeline.manifest.motion_defaults``), ``evaluate`` and any bench that builds its own spec
through ``resolve_spec``. Help texts and the docs take their numbers from these constants
(``tests/test_docs_defaults.py`` checks the docs against them).

The same for every transition: ``SAMPLER`` (what a transition no schedule covers runs; the
winner of ``bench optimizer``), ``SCHEDULE_SAMPLER`` (what a schedule without ``samplers``
runs: the thesis's chained sampler), ``MIN_DURATION`` (s, the shortest transition: the cut is
searched from there on; the thesis manifests set 0), ``END`` (how an exported clip reaches
the goal pose, ``docs/export.md``), ``CUT`` (where it is cut: searched near the optimizer's cut
for the clip that meets the shipping targets; the thesis manifests keep the fitness cut), the budget (``SAMPLES``, ``RANDOM_SAMPLES``,
``BATCH_SIZE``), ``CONTROL_POINTS``, ``VELOCITY_WINDOW``, the head and chest penalties and
``FOOTSTEP``.

Chosen per transition by its *case* (``classify``): the sigmas named in ``AUTO_SIGMAS``
(including the root goal R), the balance layer and the initial guess, from ``DEFAULTS``:

- ``still``: neither end moves: the thesis's method (no layer, the thesis's guess, the core's
  sigmas; ``Sigmas()`` and a bare ``TransitionSpec`` are this case's, a test keeps them so);
- ``out of motion``: the source moves, the target does not (walk -> crouch): the balance
  layer, the crossfade guess, sigma_J for footsteps, a tighter pose goal sigma_P and the
  foot-slip goal sigma_S, no root goal (at the leave position it asks a walker to stop dead)
  and the tracked tail (the body joins the target clip);
- ``out of an in-place cycle``: the source moves by its feet but its root does not travel (a
  walk or run cycle authored in place, RobotExpressive's Walking and Running): as out of
  motion, but the root goal at the leave position (where such a cycle stays) and no tail.
  Measured at 1000 samples x 2 seeds on the robot's Walking/Running -> stand, crouch, Idle
  (12 runs): with no root goal and the tail, 6 of 12 best clips fell; with the root goal and
  no tail, 2 (``docs/moving.md``);
- ``into motion``: the target moves (crouch -> walk): the layer, the crossfade guess and
  sigma_J for footsteps, but the still pose goal and no foot-slip goal, and a tracked tail
  whose servo targets follow the target clip's 0.4 s *up to* its enter time
  (``INTO_MOTION_TAIL``), so the body arrives through the target's own motion. Measured on the
  studio graph's 28 transitions into a walk or run at 4000 samples, two seeds each: physics
  better 7 and 8 without the tail, 12 and 14 with it (``docs/moving.md``, "Strength");
- ``out of a supported pose``: a still source that rests on props of its own
  (``[[states.NAME.boxes]]``, ``pipeline.motion.props``: a seated clip on its chair) into a
  still target: the still case's, but sigma_J 1000: rising off a seat is a push-off whose
  contact impacts make mu_J 1e5-1e6 like a footstep's. Measured on the studio graph's
  RobotExpressive Sitting@0.4 (with its seat) -> stand, crouch, Idle at 4000 samples: at 100
  every best run scored below the hard cut (f 2.6e-5 .. 2.8e-4 against 0.005 .. 0.023: no
  transition); at 1000 all three found one (f 0.017, 0.11, 0.029). And the crossfade guess:
  from the thesis's straight line the simulated robot never rose off the seat (the end did
  the stand-up in 0.3 s: 0 physics better, 7 mixed, 2 falls over the three transitions at
  seeds 14, 15, 16); from the crossfade guess it does (5 physics better, 1 mixed, 3 falls).

Every moving case (out of motion, out of an in-place cycle, into motion) also gets twice the
rig's ``strength`` (``MOVING_STRENGTH``: the torque limits' bound, 200 N m on humanoid30
instead of 100): holding RobotExpressive's Walking at 0.5 s (the body sinking at 0.66 m/s on
bent knees) takes 152 N m at a knee, and a landing out of its Running at 100 N m collapses the
hips from 0.96 to 0.49 m. On the studio graph at its full budget (56 transitions) it took the
verdicts from 26 physics better / 4 crossfade better (all four falls) to 27 / 2 (30 / 0 with
the run ids, so the seeds, of before; ``docs/moving.md``, "Strength"). The still and supported
cases keep the rig's own (1: the thesis's; left out of the run's identity, so those runs keep
their ids).

Why these numbers (measured; ``docs/moving.md``, README's *Moving sources*): sigma_J = 100 is
calibrated on stand -> crouch; one simulated footstep's contact impacts alone make mu_J about
1e5-1e6 (m/s^3)^2, so at 100 every transition with a step scores below the hard cut. Without
the layer and the crossfade guess every best clip of walk -> crouch falls; with them 3 of 3
stay up. At sigma_P = 0.2 m the best clips of RobotExpressive's walk -> idle stop with the
pose 0.15 m off the goal; at 0.05 m the pose goal wins (0.05-0.06 m). Into a walk the velocity
goal matters as much as the pose: at 0.05 m stand -> walk cut early with a velocity jump of
1.1-1.2 m/s into the walk (0.7-0.8 at 0.2). The foot-slip goal out of motion keeps the
simulated feet from sliding to a stop (walk -> crouch: 0.25 of the crossfade's sliding instead
of 0.74); it was measured only out of motion.

The classifier (``classify``) is one replaceable function: it measures each end's motion
speed (``pipeline.motion.moving.state_speed``: over a 0.2 s window of the clip around the
state's time, the median of the root's or the feet's horizontal speed, whichever is larger)
against ``MOVING_SPEED`` and returns a ``Motion``, which says the case and why. Nothing in the
core imports this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Mapping

from pipeline.errors import ConfigError, PipelineError
from pipeline.motion.balance import BalanceGains
from pipeline.motion.guesses import CrossfadeGuess
from pipeline.motion.spec import Sigmas, TransitionSpec
from pipeline.motion.tail import TrackedTail

AUTO = "auto"  # the explicit marker: "chosen per transition by this policy"

SAMPLER = "cma"
SCHEDULE_SAMPLER = "sequential"
MIN_DURATION = 0.3  # s
END = "planted"
CUT = "search"  # where the exported clip is cut (pipeline.export.cut); the thesis: "fitness"
# the budget and the goals' shape, the same for every transition too (docs/manifest.md)
SAMPLES = 4000  # evaluations per run
RANDOM_SAMPLES = 250  # uniform samples after each reset of a kd-tree sampler
BATCH_SIZE = 32  # samples asked together
CONTROL_POINTS = 5  # K
VELOCITY_WINDOW = 0.2  # s, dt_v of the state velocities
HEAD_PENALTY = 1.0  # m_h
CHEST_PENALTY = 1.0  # m_c
FOOTSTEP = 0.4  # m, one footstep (``footsteps = N`` goals)

MOVING_SPEED = 0.25  # m/s, the motion speed (moving.state_speed) above which a state moves

STILL, OUT_OF_MOTION, INTO_MOTION = "still", "out of motion", "into motion"
OUT_OF_PLACE_CYCLE = "out of an in-place cycle"  # the source moves, its root does not travel
OUT_OF_SUPPORT = "out of a supported pose"  # a still source resting on its own props (a seat)
CASES = (STILL, OUT_OF_MOTION, OUT_OF_PLACE_CYCLE, INTO_MOTION, OUT_OF_SUPPORT)
AUTO_SIGMAS = ("P", "R", "J", "S")  # the sigmas "auto" chooses (the others: the still ones)
LAYERS = ("balance", "guess", "tail", "strength")  # the settings besides the sigmas
AUTO_SETTINGS = LAYERS + tuple(f"sigma.{n}" for n in AUTO_SIGMAS)
MOVING_STRENGTH = 2.0  # x the rig's torque_max wherever a transition moves (module docstring)
# into motion the tail follows the target's frames up to its enter time (module docstring)
INTO_MOTION_TAIL = TrackedTail(start=-TrackedTail().duration)
SIGMA_UNITS = {"P": "m", "R": "m", "V": "m/s", "J": "m/s^3", "D": "", "S": "m/s"}


@dataclass(frozen=True)
class CaseDefaults:
    """One case's defaults: all six sigmas (P, R m; V m/s; J m/s^3; D; S m/s, inf = off), the
    balance layer's gains (None = off), the crossfade guess (None = the thesis's guess) and the
    tracked tail (``pipeline.motion.tail``; None = off: the simulation ends at the last control
    point) and the servos' ``strength`` (x the rig's torque_max)."""

    sigmas: Sigmas
    balance: BalanceGains | None
    guess: CrossfadeGuess | None
    tail: TrackedTail | None = None
    strength: float = 1.0


_STILL_SIGMAS = Sigmas(P=0.2, R=0.2, V=0.4, J=100.0, D=1.0, S=math.inf)
DEFAULTS: dict[str, CaseDefaults] = {
    STILL: CaseDefaults(_STILL_SIGMAS, None, None),
    OUT_OF_MOTION: CaseDefaults(Sigmas(P=0.05, R=math.inf, V=0.4, J=1000.0, D=1.0, S=0.3),
                                BalanceGains(), CrossfadeGuess(), TrackedTail(), MOVING_STRENGTH),
    OUT_OF_PLACE_CYCLE: CaseDefaults(Sigmas(P=0.05, R=0.2, V=0.4, J=1000.0, D=1.0, S=0.3),
                                     BalanceGains(), CrossfadeGuess(), None, MOVING_STRENGTH),
    INTO_MOTION: CaseDefaults(Sigmas(P=0.2, R=0.2, V=0.4, J=1000.0, D=1.0, S=math.inf),
                              BalanceGains(), CrossfadeGuess(), INTO_MOTION_TAIL, MOVING_STRENGTH),
    OUT_OF_SUPPORT: CaseDefaults(replace(_STILL_SIGMAS, J=1000.0), None, CrossfadeGuess()),
}
BASE_SIGMAS = _STILL_SIGMAS  # the sigmas not chosen per case (V, D) are these in every case


@dataclass(frozen=True)
class Motion:
    """Why a transition is in its case: ``case`` (one of ``CASES``), each end's measured speed
    (m/s, ``pipeline.motion.moving.state_speed``) and the ``threshold`` (m/s) it was compared with."""

    case: str
    source_speed: float
    target_speed: float
    threshold: float = MOVING_SPEED
    source_root_speed: float | None = None  # m/s, the source root's travel (None: not measured)
    source_props: int = 0  # boxes the source state brings (pipeline.motion.props)

    @property
    def moves(self) -> bool:
        """True unless the transition is still (the resolved manifest spells moving ones out)."""
        return self.case != STILL

    def why(self, source: str = "source", target: str = "target") -> str:
        """'out of motion (walk 1.18 m/s > 0.25 m/s, crouch 0.00 m/s <= 0.25 m/s)'."""
        root = "" if self.case != OUT_OF_PLACE_CYCLE else \
            f", its root {self.source_root_speed:.2f} m/s <= {self.threshold:g} m/s"
        props = "" if self.case != OUT_OF_SUPPORT else \
            f"{source} rests on its own {self.source_props} box(es); "
        return f"{self.case} ({props}{_compare(source, self.source_speed, self.threshold)}" \
               f"{root}, {_compare(target, self.target_speed, self.threshold)})"


def _compare(name: str, speed: float, threshold: float) -> str:
    op = ">" if speed > threshold else "<="
    return f"{name} {speed:.2f} m/s {op} {threshold:g} m/s"


def case_of(source_moves: bool, target_moves: bool, source_travels: bool = True,
            source_supported: bool = False) -> str:
    """The case of a transition whose source / target state moves (or not), whose moving
    source's root travels (a walk) or stays in place (an in-place walk cycle), and whose still
    source rests on its own props (a seat) or not."""
    if target_moves:
        return INTO_MOTION
    if not source_moves:
        return OUT_OF_SUPPORT if source_supported else STILL
    return OUT_OF_MOTION if source_travels else OUT_OF_PLACE_CYCLE


def classify(rig: str, source, target) -> Motion:
    """The classifier: is a transition still, out of motion or into motion, and why.

    source, target: states with ``clip``, ``at`` (s) and ``bone_map`` (a ``ClipState`` or a
    manifest ``StateDef``). A clip that cannot be loaded raises a
    ConfigError whose ``field`` is "source" or "target".
    """
    (src, src_root), (dst, _) = (_speeds(rig, s, end)
                                 for s, end in ((source, "source"), (target, "target")))
    props = len(getattr(source, "boxes", ()) or ())  # a manifest state's own props
    case = case_of(src > MOVING_SPEED, dst > MOVING_SPEED, src_root > MOVING_SPEED, props > 0)
    return Motion(case, src, dst, source_root_speed=src_root, source_props=props)


def _speeds(rig: str, state, end: str) -> tuple[float, float]:
    from pipeline.motion.moving import state_speeds

    try:
        return state_speeds(rig, state.clip, state.at, tuple(state.bone_map))
    except PipelineError as exc:
        raise ConfigError(str(exc), field=end) from None


@dataclass(frozen=True)
class Resolved:
    """One transition's settings with every "auto" chosen, and why: its ``motion``, the
    ``sigmas``, ``balance`` and ``guess`` it gets, and ``auto``: which of ``AUTO_SETTINGS``
    the policy chose (the others were given)."""

    motion: Motion
    sigmas: Sigmas
    balance: BalanceGains | None
    guess: CrossfadeGuess | None
    auto: frozenset[str] = field(default_factory=frozenset)
    tail: TrackedTail | None = None
    strength: float = 1.0


def resolve(motion: Motion, *, sigmas: Mapping[str, float | str] | None = None,
            balance: BalanceGains | None | str = AUTO,
            guess: CrossfadeGuess | None | str = AUTO,
            tail: TrackedTail | None | str = AUTO,
            strength: float | str = AUTO) -> Resolved:
    """The one resolver: ``motion``'s case defaults for every setting given as ``AUTO``.

    sigmas: sigma name -> value or ``AUTO``; a name not given is ``AUTO`` (any sigma may be:
    those outside ``AUTO_SIGMAS`` are the same in every case). balance, guess, tail: a value
    (None = off / the thesis's guess / no tail) or ``AUTO``; strength: a number or ``AUTO``.
    """
    d, given = DEFAULTS[motion.case], dict(sigmas or {})
    auto = {f"sigma.{n}" for n in Sigmas.NAMES if given.get(n, AUTO) == AUTO}
    values = {n: getattr(d.sigmas, n) if f"sigma.{n}" in auto else given[n]
              for n in Sigmas.NAMES}
    auto &= set(AUTO_SETTINGS)
    given_layers = {"balance": balance, "guess": guess, "tail": tail, "strength": strength}
    auto |= {k for k, v in given_layers.items() if v == AUTO}
    chosen = {k: getattr(d, k) if v == AUTO else v for k, v in given_layers.items()}
    return Resolved(motion, Sigmas(**values), auto=frozenset(auto), **chosen)


def resolve_spec(spec: TransitionSpec, *, sigmas: Mapping[str, float | str] | None = None,
                 balance: BalanceGains | None | str = AUTO,
                 guess: CrossfadeGuess | None | str = AUTO,
                 tail: TrackedTail | None | str = AUTO,
                 strength: float | str = AUTO) -> tuple[TransitionSpec, Resolved]:
    """``spec`` with its sigmas, balance layer and guess resolved (``classify`` then
    ``resolve``; the arguments as ``resolve``'s, a sigma not given is "auto"): what
    ``evaluate`` and a bench that builds its own spec run. Returns the spec and the why."""
    r = resolve(classify(spec.rig, spec.source, spec.target),
                sigmas=sigmas, balance=balance, guess=guess, tail=tail, strength=strength)
    return replace(spec, sigmas=r.sigmas, balance=r.balance, guess=r.guess, tail=r.tail,
                   strength=r.strength), r


def auto_text(setting: str) -> str:
    """What "auto" gives ``setting`` ("balance", "guess" or "sigma.X") per case, as text for
    help and docs: 'auto: 0.2 still, 0.05 out of motion, 0.2 into motion'."""
    values = [format_value(setting, _case_value(DEFAULTS[c], setting)) for c in CASES]
    if len(set(values)) == 1:
        return f"auto: {values[0]} in every case"
    return "auto: " + ", ".join(f"{v} {c}" for v, c in zip(values, CASES))


def _case_value(d: CaseDefaults, setting: str):
    if setting.startswith("sigma."):
        return getattr(d.sigmas, setting.split(".", 1)[1])
    return getattr(d, setting)


def format_value(setting: str, value) -> str:
    """A setting's value as short text: a sigma as '0.05' or 'off', the layer 'on'/'off', the
    guess 'crossfade'/'thesis' (a non-default layer or guess: 'on (custom)')."""
    if setting == "balance":
        return "off" if value is None else "on" + ("" if value == BalanceGains() else " (custom)")
    if setting == "guess":
        return "thesis" if value is None else "crossfade" + (
            "" if value == CrossfadeGuess() else " (custom)")
    if setting == "tail":
        if value is None:
            return "off"
        known = {TrackedTail(): "", INTO_MOTION_TAIL: " up to the enter time"}
        return f"{value.duration:g} s" + known.get(value, " (custom)")
    if setting == "strength":
        return f"{value:g}x"
    return "off" if math.isinf(value) else f"{value:g}"


def defaults_table() -> str:
    """The per-case defaults as a Markdown table (docs/manifest.md carries it verbatim)."""
    rows = ["| setting | " + " | ".join(CASES) + " |", "|---|" + "---|" * len(CASES)]
    for s in LAYERS + tuple(f"sigma.{n}" for n in Sigmas.NAMES):
        unit = SIGMA_UNITS.get(s.split(".")[-1], "") if s.startswith("sigma.") else ""
        label = f"`{s}`" + (f" ({unit})" if unit else "") + ("" if s in AUTO_SETTINGS else
                                                             ", not auto")
        rows.append(f"| {label} | " + " | ".join(
            format_value(s, _case_value(DEFAULTS[c], s)) for c in CASES) + " |")
    return "\n".join(rows)
