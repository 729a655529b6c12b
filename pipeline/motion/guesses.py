"""Initial guesses other than the thesis's (docs/moving.md): named, opt-in.

``thesis`` (``ParameterSpace.initial_guess``, thesis 8.4): a straight line in joint space from
the start pose to the end pose, which ignores the source's momentum.

``crossfade``: the joint angles of the crossfade a user would otherwise ship (the source clip
keeps playing from its leave time while it blends into the target clip, which plays into its
enter time; ``pipeline.quality.crossfade``), with the blend held off for ``delay`` seconds
(the source just continues: a step in progress is finished) and then ramped over ``blend``
seconds with a smoothstep weight (no velocity jump at either end). The K control points sit at
equal spacing over delay + blend, each holding the crossfade's angles ``lead`` seconds ahead of
its time (servos lag their targets); the torque limits are ``torque`` times the maximum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import ConfigError
from pipeline.motion.params import MAX_DURATION, Controls

GUESSES = ("thesis", "crossfade")


@dataclass(frozen=True)
class CrossfadeGuess:
    """delay, blend, lead: s; torque: fraction of the rig's maximum (0..1]. Defaults: the best
    of the probes on walk -> crouch (docs/moving.md)."""

    delay: float = 0.3
    blend: float = 0.5
    lead: float = 0.05
    torque: float = 1.0

    def __post_init__(self) -> None:
        for name in ("delay", "blend", "lead", "torque"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) \
                    or v < 0:
                raise ConfigError(f"expected a number >= 0, got {v!r}", field=f"guess.{name}")
            object.__setattr__(self, name, float(v))
        if self.blend <= 0:
            raise ConfigError(f"blend must be > 0 s, got {self.blend}", field="guess.blend")
        if not 0 < self.torque <= 1:
            raise ConfigError(f"torque must be a fraction of the maximum in (0, 1], got "
                              f"{self.torque}", field="guess.torque")


def smoothstep(u: np.ndarray) -> np.ndarray:
    """3u^2 - 2u^3 on u clipped to [0, 1]."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def crossfade_angles(source, leave: float, target, enter: float, times: np.ndarray,
                     g: CrossfadeGuess) -> np.ndarray:
    """(n, J) hinge angles (rad) of the delayed crossfade at ``times`` (n,) s after the leave
    time. source, target: clips (``sample``, ``duration``); leave, enter: clip times (s)."""
    total = g.delay + g.blend
    out = []
    for t in np.asarray(times, dtype=float):
        w = float(smoothstep(np.array((t - g.delay) / g.blend)))
        a = source.sample(min(max(leave + t, 0.0), source.duration))[7:]
        b = target.sample(min(max(enter - total + t, 0.0), target.duration))[7:]
        out.append(a + w * (b - a))
    return np.array(out)


def crossfade_controls(space, source, leave: float, target, enter: float,
                       g: CrossfadeGuess) -> Controls:
    """The K control points of the crossfade guess (durations clipped to MAX_DURATION)."""
    K = space.K
    total = g.delay + g.blend
    step = min(total / K, MAX_DURATION)
    knots = step * np.arange(1, K + 1)
    angles = crossfade_angles(source, leave, target, enter, knots + g.lead, g)
    return Controls(np.full(K, step), np.clip(angles, space.lo, space.hi),
                    np.full((K, space.G), g.torque * space.torque_max))
