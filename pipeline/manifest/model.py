"""The validated manifest: frozen dataclasses, no I/O (docs/manifest.md).

``pipeline.manifest.load_manifest`` builds these from a TOML file; ``pipeline.jobs`` expands them
into chains of runs. Every value here is already checked, defaults applied and paths resolved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from pipeline import defaults as policy
from pipeline.motion.balance import BalanceGains
from pipeline.motion.guesses import CrossfadeGuess
from pipeline.motion.spec import Box, Environment, Sigmas
from pipeline.motion.tail import TrackedTail
from pipeline.samplers.registry import SAMPLER_NAMES

SINGLE = "single"  # the pseudo-schedule of a transition no schedule covers (reserved name)
SAMPLERS = SAMPLER_NAMES
# what a transition no schedule covers runs when the manifest names no sampler, and what a
# schedule without `samplers` runs (pipeline.defaults)
UNSCHEDULED_SAMPLERS = (policy.SAMPLER,)
SCHEDULE_SAMPLERS = (policy.SCHEDULE_SAMPLER,)
CHAINED_SAMPLERS = ("sequential", "restart-best", "cma-warm")  # carry state from step to step
SIGMA_PARAMS = tuple(f"sigma.{n}" for n in Sigmas.NAMES)
VARY_PARAMS = SIGMA_PARAMS + ("heading", "root_offset.forward", "root_offset.left", "footsteps")
DEFAULT_FOOTSTEP_M = policy.FOOTSTEP
AUTO = policy.AUTO  # balance, guess and AUTO_SIGMAS: chosen per transition (pipeline.defaults)
AUTO_SIGMAS = frozenset(policy.AUTO_SIGMAS)  # the sigmas that may be "auto"


@dataclass(frozen=True)
class RunSettings:
    """Budget and goal settings of one transition (defaults, overridable per transition).

    samples: evaluations per run; random_samples: uniform samples after each sampler reset;
    batch_size: samples asked from the frozen tree and evaluated together (one worker task
    evaluates the whole run; the batch is the ask/tell granularity); control_points: K;
    velocity_window: dt_v (s); head_penalty / chest_penalty: m_h, m_c; min_duration: the
    shortest transition (s): the cut is searched from there on (0 = the thesis's method);
    balance: the balance feedback layer's gains (None = off); guess: the crossfade initial
    guess's parameters (None = the thesis's guess); either may be ``AUTO``: resolved per
    transition by the defaults policy (``pipeline.defaults``), as are the sigmas named in
    ``auto_sigmas`` (``AUTO_SIGMAS`` the manifest did not set, or set to "auto"; ``sigmas``
    then holds placeholders). Unset values are the policy's. tail: the tracked tail
    (``pipeline.motion.tail``; None = off), ``AUTO`` too; strength: the servos' torque bound
    (x the rig's torque_max, ``TransitionSpec.strength``) or ``AUTO``.
    """

    samples: int = policy.SAMPLES
    random_samples: int = policy.RANDOM_SAMPLES
    batch_size: int = policy.BATCH_SIZE
    control_points: int = policy.CONTROL_POINTS
    sigmas: Sigmas = policy.BASE_SIGMAS
    velocity_window: float = policy.VELOCITY_WINDOW
    head_penalty: float = policy.HEAD_PENALTY
    chest_penalty: float = policy.CHEST_PENALTY
    min_duration: float = policy.MIN_DURATION
    balance: BalanceGains | None | str = AUTO
    guess: CrossfadeGuess | None | str = AUTO
    tail: TrackedTail | None | str = AUTO
    strength: float | str = AUTO
    auto_sigmas: frozenset[str] = AUTO_SIGMAS
    moving: bool = False  # the transition moves (set when "auto" is resolved)

    def scaled(self, factor: float) -> "RunSettings":
        """Budgets multiplied by ``factor``, each rounded and kept >= 1 (0 random stays 0)."""
        return replace(self, samples=scale_count(self.samples, factor),
                       random_samples=scale_count(self.random_samples, factor))


@dataclass(frozen=True)
class StateDef:
    """A named clip state: ``clip`` is a built-in name or an absolute file path (``#Anim``
    suffix for a glTF animation), ``at`` the time in the clip (s); ``boxes``: the state's own
    props in the clip's frame (``pipeline.motion.props``: a sitting clip's chair)."""

    name: str
    clip: str
    at: float
    bone_map: tuple[tuple[str, str], ...] = ()
    boxes: tuple[Box, ...] = ()


@dataclass(frozen=True)
class TransitionDef:
    """One transition: ``source`` -> ``target`` state names, goal transform, settings.

    root_offset: (forward, left) metres in the source's heading frame; heading: degrees.
    allow_same: the manifest's reason for a transition from a state to itself ("" = not allowed).
    warm_start: a re-run of this transition with changed goals, into a run directory that holds
    an earlier run of it with a chained sampler, starts from that run's last sampler state
    (``pipeline.runner.warmstart``); not part of any run's identity.
    resolution: what the defaults policy chose for its "auto" settings and why (set when the
    manifest is read; ``validate --explain``); not part of its identity or equality.
    """

    name: str
    source: str
    target: str
    root_offset: tuple[float, float]
    heading: float
    settings: RunSettings
    allow_same: str = ""
    warm_start: bool = True
    resolution: policy.Resolved | None = field(default=None, compare=False)


@dataclass(frozen=True)
class ScheduleDef:
    """A parameter sweep: one chain per (transition, sampler, repeat) over ``values``."""

    name: str
    vary: str
    values: tuple[float, ...]
    samplers: tuple[str, ...]
    repeats: int
    transitions: tuple[str, ...]

    @property
    def chained(self) -> bool:
        return len(self.values) > 1


@dataclass(frozen=True)
class Manifest:
    """A whole validated manifest.

    source: the manifest file (absolute); base_dir: where its relative paths were resolved;
    samplers / repeats: what unscheduled transitions run; sampler_options: extra
    ``SamplerConfig`` fields (name, value) for every sampler; scale: the ``--scale`` applied;
    budget_scale: the ``--budget-scale`` applied (budgets and random samples only);
    repeats_set: the ``--repeats`` applied to every schedule and the defaults (0: none);
    export_end: how exported clips reach the goal pose ("planted", "inertialize" or "linear").
    export_cut: where exported clips are cut ("search": near the optimizer's cut, for the clip
    that meets the shipping targets; "fitness": at the optimizer's cut).
    allow_start_overlap: the manifest's reason to accept obstacles that intersect a start
    pose ("" = refused); warnings: what validation accepted but the user should hear
    (the CLI prints them; not part of the manifest's identity).
    """

    name: str
    source: str
    base_dir: str
    rig: str
    seed: int
    footstep: float
    states: tuple[StateDef, ...]
    transitions: tuple[TransitionDef, ...]
    schedules: tuple[ScheduleDef, ...]
    environment: Environment
    samplers: tuple[str, ...] = UNSCHEDULED_SAMPLERS
    repeats: int = 1
    retries: int | None = None  # [defaults] retries (None: "auto"; pipeline.retries)
    sampler_options: tuple[tuple[str, float], ...] = ()
    description: str = ""
    scale: float = 1.0
    budget_scale: float = 1.0
    repeats_set: int = 0
    export_end: str = policy.END  # [export] end: the clip's end treatment (docs/export.md)
    export_cut: str = policy.CUT  # [export] cut: "search" or "fitness" (docs/export.md)
    export_skeleton: str = "rig"  # [export] skeleton: "rig" or "source" (docs/export.md)
    export_via: bool = True  # [export] via: out of / into a seat through a still state
    allow_start_overlap: str = ""
    warnings: tuple[str, ...] = ()

    def state(self, name: str) -> StateDef:
        return next(s for s in self.states if s.name == name)

    def transition(self, name: str) -> TransitionDef:
        return next(t for t in self.transitions if t.name == name)

    def scaled(self, factor: float) -> "Manifest":
        """Budgets, random samples and repeats times ``factor`` (rounded, >= 1)."""
        if factor == 1.0:
            return self
        return replace(
            self,
            transitions=tuple(replace(t, settings=t.settings.scaled(factor))
                              for t in self.transitions),
            schedules=tuple(replace(s, repeats=scale_count(s.repeats, factor))
                            for s in self.schedules),
            repeats=scale_count(self.repeats, factor),
            scale=self.scale * factor,
        )

    def budget_scaled(self, factor: float) -> "Manifest":
        """Budgets and random samples times ``factor`` (rounded, >= 1); repeats unchanged."""
        if factor == 1.0:
            return self
        return replace(self, transitions=tuple(replace(t, settings=t.settings.scaled(factor))
                                               for t in self.transitions),
                       budget_scale=self.budget_scale * factor)

    def with_repeats(self, repeats: int) -> "Manifest":
        """Every schedule and the unscheduled transitions run ``repeats`` times; budgets
        unchanged. Run ids do not depend on the count, so repeat k keeps its id."""
        return replace(self, schedules=tuple(replace(s, repeats=repeats) for s in self.schedules),
                       repeats=repeats, repeats_set=repeats)


def scale_count(count: int, factor: float) -> int:
    """``round(count * factor)``, at least 1 (a count of 0 stays 0)."""
    if count == 0:
        return 0
    return max(1, int(math.floor(count * factor + 0.5)))
