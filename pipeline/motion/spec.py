"""Plain, frozen, validated data describing one transition problem.

A ``TransitionSpec`` is everything needed to rebuild a problem in another process (a Ray worker):
rig name, source and target states (clip + time), goal transform, goal sigmas, environment and
the number of control points. It holds no arrays and no MuJoCo objects, so it hashes, compares
and serializes trivially; ``build_problem`` turns it into a ``TransitionProblem``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from pipeline.errors import ConfigError
from pipeline.motion.balance import BalanceGains
from pipeline.motion.guesses import CrossfadeGuess
from pipeline.motion.tail import TrackedTail

FOOTSTEP_M = 0.4  # one footstep (docs/design.md#states)
# s: a bare spec's shortest transition, the defaults policy's (pipeline.defaults.MIN_DURATION,
# a test keeps them equal; a shorter one is a hard cut in disguise); the thesis's manifests set
# 0, its own eq. 8.7 over every frame
DEFAULT_MIN_DURATION = 0.3
MIN_STRENGTH, MAX_STRENGTH = 0.25, 10.0  # x the rig's torque_max


def check_strength(value) -> float:
    """``value`` as a float if it is a strength (a number in [MIN_STRENGTH, MAX_STRENGTH]),
    else ConfigError on the field ``strength``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            MIN_STRENGTH <= value <= MAX_STRENGTH):
        raise ConfigError(f"expected a number from {MIN_STRENGTH:g} to {MAX_STRENGTH:g} (x the "
                          f"rig's torque_max), got {value!r}", field="strength")
    return float(value)


def _check_finite(name: str, values) -> None:
    for v in values:
        if not math.isfinite(float(v)):
            raise ConfigError(f"expected finite numbers, got {list(values)!r}", field=name)


@dataclass(frozen=True)
class Sigmas:
    """Goal sigmas (priorities) of eq. 8.6 and 8.14. ``math.inf`` switches a goal off.

    P, R: metres; V: m/s; J: m/s^3 (``goals.JERK_UNIT``); D: collision units.
    S: m/s, the optional foot-slip goal (``goals.foot_slip``; not in the thesis): off (inf)
    here; manifests default it to "auto" (the defaults policy, ``pipeline.defaults``: on out
    of motion into a still target, off otherwise); an optional goal that is off is left out of the run's
    identity (``OPTIONAL``), so runs without it keep their ids, seeds and results.
    Defaults: with P = R = 0.2 m, standing still (cutting at the first frame) scores well below
    the initial guess on stand -> crouch, so the landscape rewards actually reaching the goal;
    0.3 m (the thesis's mid-range) let "do nothing" win there. These defaults are a still
    transition's in the defaults policy (``pipeline.defaults``; a test keeps them equal).
    """

    P: float = 0.2
    R: float = 0.2
    V: float = 0.4
    J: float = 100.0
    D: float = 1.0
    S: float = math.inf

    NAMES = ("P", "R", "V", "J", "D", "S")
    OPTIONAL = ("S",)  # goals beyond the thesis's: omitted from identities while off

    def __post_init__(self) -> None:
        for name in self.NAMES:
            v = float(getattr(self, name))
            if math.isnan(v) or v <= 0:
                raise ConfigError(f"a sigma must be > 0 (or inf to switch the goal off), got {v}",
                                  field=f"sigma.{name}")
            object.__setattr__(self, name, v)

    def with_value(self, name: str, value: float) -> "Sigmas":
        if name not in self.NAMES:
            raise ConfigError(f"unknown sigma {name!r}; expected one of {', '.join(self.NAMES)}",
                              field="sigma")
        return replace(self, **{name: value})


@dataclass(frozen=True)
class ClipState:
    """A state taken from a clip at time ``at`` (s). ``clip`` is a built-in clip name
    (``stand``) or a file path (``x.bvh``, ``x.glb#Anim``, ``x.toml``); ``bone_map`` maps the
    file's bone names to rig bones for files no built-in map covers."""

    clip: str
    at: float = 0.0
    bone_map: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        _check_finite("at", [self.at])
        object.__setattr__(self, "at", float(self.at))


@dataclass(frozen=True)
class Box:
    """An obstacle box: centre ``pos`` (m, world, Z up), half-sizes ``size`` (m), ``yaw`` (deg)."""

    pos: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _check_finite("pos", self.pos)
        _check_finite("size", self.size)
        if len(self.pos) != 3 or len(self.size) != 3:
            raise ConfigError("pos and size need 3 numbers each", field="boxes")
        if min(self.size) <= 0:
            raise ConfigError(f"half-sizes must be > 0, got {self.size}", field="boxes.size")
        object.__setattr__(self, "pos", tuple(float(v) for v in self.pos))
        object.__setattr__(self, "size", tuple(float(v) for v in self.size))


@dataclass(frozen=True)
class MeshProp:
    """A mesh obstacle loaded with trimesh: file ``path``, placed at ``pos`` (m), ``yaw`` (deg),
    uniformly ``scale``d. Z up in the world; glTF files (Y up) are rotated to Z up on load."""

    path: str
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    scale: float = 1.0


@dataclass(frozen=True)
class Environment:
    """Ground plane (always) plus obstacles."""

    boxes: tuple[Box, ...] = ()
    meshes: tuple[MeshProp, ...] = ()


@dataclass(frozen=True)
class TransitionSpec:
    """One transition problem (docs/design.md).

    root_offset: (forward, left) metres in the source's heading frame, added to the target root.
    heading: degrees, counter-clockwise about Z, applied to the target pose.
    control_points: K >= 1; the problem has D = 34 K parameters.
    velocity_window: dt_v (s) of the backward difference for state velocities (eq. 8.1).
    head_penalty, chest_penalty: m_h, m_c of eq. 8.12-8.13.
    min_duration: s; the cut i_max is searched only over frames at t >= min_duration, so a
    transition lasts at least this long (0 = the thesis's eq. 8.7 over every frame, where the
    best can be a hard cut at the first frame). ``DEFAULT_MIN_DURATION`` unless set.
    balance: the balance feedback layer's gains (``pipeline.motion.balance``), None = off
    (the thesis's open-loop servo targets).
    guess: the crossfade initial guess's parameters (``pipeline.motion.guesses``), None = the
    thesis's initial guess (8.4).
    tail: the tracked tail (``pipeline.motion.tail``): the simulation goes on into the target
    clip after the last control point and the cut is searched there too; None = off (the
    thesis's: the simulation ends at the last control point).
    strength: the servos' torque bound as a multiple of the rig's ``torque_max`` (1 = the
    rig's own, humanoid30's 100 N m, the thesis's); the optimized torque limits range over
    [0, strength x torque_max]. Between ``MIN_STRENGTH`` and ``MAX_STRENGTH``.
    """

    source: ClipState
    target: ClipState
    rig: str = "humanoid30"
    root_offset: tuple[float, float] = (0.0, 0.0)
    heading: float = 0.0
    sigmas: Sigmas = field(default_factory=Sigmas)
    control_points: int = 5
    environment: Environment = field(default_factory=Environment)
    velocity_window: float = 0.2
    head_penalty: float = 1.0
    chest_penalty: float = 1.0
    min_duration: float = DEFAULT_MIN_DURATION
    balance: BalanceGains | None = None
    guess: CrossfadeGuess | None = None
    tail: TrackedTail | None = None
    strength: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "strength", check_strength(self.strength))
        if isinstance(self.control_points, bool) or int(self.control_points) != self.control_points \
                or self.control_points < 1:
            raise ConfigError(f"K must be an integer >= 1, got {self.control_points!r}",
                              field="control_points")
        if len(self.root_offset) != 2:
            raise ConfigError(f"expected [forward, left] metres, got {self.root_offset!r}",
                              field="root_offset")
        _check_finite("root_offset", self.root_offset)
        _check_finite("heading", [self.heading])
        if not (self.velocity_window > 0 and math.isfinite(self.velocity_window)):
            raise ConfigError(f"must be > 0 s, got {self.velocity_window!r}",
                              field="velocity_window")
        if isinstance(self.min_duration, bool) or not (
                isinstance(self.min_duration, (int, float)) and math.isfinite(self.min_duration)
                and self.min_duration >= 0):
            raise ConfigError(f"expected a number of seconds >= 0, got {self.min_duration!r}",
                              field="min_duration")
        object.__setattr__(self, "root_offset", tuple(float(v) for v in self.root_offset))
        object.__setattr__(self, "min_duration", float(self.min_duration))
        if self.balance is not None and not isinstance(self.balance, BalanceGains):
            raise ConfigError(f"expected BalanceGains or None, got {self.balance!r}",
                              field="balance")
        if self.guess is not None and not isinstance(self.guess, CrossfadeGuess):
            raise ConfigError(f"expected CrossfadeGuess or None, got {self.guess!r}",
                              field="guess")
        if self.tail is not None and not isinstance(self.tail, TrackedTail):
            raise ConfigError(f"expected TrackedTail or None, got {self.tail!r}", field="tail")

    def with_sigmas(self, sigmas: Sigmas) -> "TransitionSpec":
        return replace(self, sigmas=sigmas)
