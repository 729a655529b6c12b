"""The tracked tail: the simulation goes on into the target clip after the last control point.

Without it a trajectory ends at its last control point and the cut i_max falls somewhere on
the way there: on the studio graph the simulated body ends 5-30 cm from the target pose, and
the end treatment pulls it onto the pose kinematically (the jerk and sliding it adds). With a
tail of ``duration`` s the servo targets, after the last control point, follow the target
clip's own frames from its enter time on (``lead`` s ahead: the servos lag; ``start`` s
relative to the enter time instead, where given: at ``-duration`` the tail's frames are the
clip's last ``duration`` s up to its enter time, so the body approaches the enter frame
through the target's own motion, as into a walk or a run), so the body joins
the target clip under its own physics (with the balance layer, when the transition has it),
and the cut is searched over the tail too: the frame where the simulated body is nearest the
target's pose and velocity, wherever it falls.

The step from the last control point's targets into the clip's is taken smoothly: the offset
between them decays with a smoothstep over ``ramp`` s (a jump in a servo target is a jolt in
every joint it drives). Torque limits stay the last control point's (the optimizer still sets
how stiffly the body tracks). The tail is part of every evaluation's simulation, so it costs
``duration`` s of physics per sample. Units: s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from pipeline.errors import ConfigError


@dataclass(frozen=True)
class TrackedTail:
    """duration: s of simulation after the last control point (> 0); lead: s the servo targets
    run ahead of the clip's time (>= 0); ramp: s over which the last control point's targets
    blend into the clip's (>= 0); start: where in the target clip the tail's frames begin, s
    relative to its enter time (any finite number; 0: at it, left out of a run's identity)."""

    duration: float = 0.4
    lead: float = 0.05
    ramp: float = 0.15
    start: float = 0.0

    NAMES = ("duration", "lead", "ramp", "start")
    OPTIONAL = ("start",)  # left out of a spec's identity at 0, so older runs keep their ids

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            signed = f.name == "start"
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or (v < 0 and not signed) or (f.name == "duration" and v == 0):
                bound = {"duration": "> 0", "start": "(finite)"}.get(f.name, ">= 0")
                raise ConfigError(f"expected a number of seconds {bound}, got {v!r}",
                                  field=f"tail.{f.name}")
            object.__setattr__(self, f.name, float(v))


def clip_targets(clip, at: float, tail: TrackedTail, dt: float,
                 joint_range: np.ndarray) -> np.ndarray:
    """(n, J) the target clip's hinge angles (rad) at ``at + start + lead + k dt`` (s; k =
    0..n-1, n = the tail's physics steps of ``dt`` s), clamped to the clip and the joint range
    (J, 2)."""
    n = max(1, int(round(tail.duration / dt)))
    t = np.clip(at + tail.start + tail.lead + np.arange(n) * dt, 0.0, clip.duration)
    angles = np.array([clip.sample(float(ti))[7:] for ti in t])
    return np.clip(angles, joint_range[:, 0], joint_range[:, 1])


def ramp_weight(n: int, dt: float, ramp: float) -> np.ndarray:
    """(n,) the share of the last control point's offset left at each tail step: a smoothstep
    from 1 at the tail's start to 0 after ``ramp`` s (0 at once for ramp 0)."""
    if ramp <= 0:
        return np.zeros(n)
    u = np.clip(np.arange(1, n + 1) * dt / ramp, 0.0, 1.0)
    return 1.0 - u * u * (3.0 - 2.0 * u)


def extend(targets: np.ndarray, limits: np.ndarray, tail_targets: np.ndarray, dt: float,
           ramp: float) -> tuple[np.ndarray, np.ndarray]:
    """A schedule's (S, J) targets and limits with the tail's (n, J) clip targets appended:
    the last row's offset from the clip decays over ``ramp`` s, the last limits are held."""
    w = ramp_weight(len(tail_targets), dt, ramp)[:, None]
    offset = targets[-1] - tail_targets[0]
    tail = tail_targets + w * offset
    return (np.concatenate([targets, tail]),
            np.concatenate([limits, np.repeat(limits[-1:], len(tail), axis=0)]))
