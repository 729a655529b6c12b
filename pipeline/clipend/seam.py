"""The velocity the clip hands over to the target clip: the target's own over its first frame.

The end treatments bring the clip's velocity at its last frame to a goal velocity (the
inertialized ends' ``dv W h_v`` term, ``inertialize``). The goal state's velocity
(``pipeline.clips.state.state_at``) is the velocity goal's: a ``velocity_window`` (0.2 s)
difference up to the enter time, an average over a fifth of a second. What the clip runs into
is the target clip as it plays on from the enter time, one frame after another; the jump into
the target (``pipeline.quality.metrics.seam_velocity_jump``) compares the clip's last frame
step with the target's first. So the ``planted`` end arrives with the target's velocity over
its first frame after the enter time (over its last frame before it when the clip ends there),
turned as the goal transform turns the target. For a walk's swinging foot or a run's the two
differ by metres per second.

Measured on the studio graph's best runs at the optimizer's cut: 9 -> 11 of 56 physics better,
the jump into the target missed by 22 -> 17 clips (``docs/export.md``).
"""

from __future__ import annotations

import mujoco
import numpy as np

from pipeline.clips import state_clip
from pipeline.clips.state import heading_of


def target_velocity(problem, model, dt: float) -> np.ndarray:
    """(6 + J,) the target clip's MuJoCo velocity (on ``model``, the rig's) over the ``dt`` s
    (one export frame) after ``problem``'s enter time, turned like its goal state (the root's linear velocity is in
    the world frame, so it turns; the angular one is in the root's frame, so it does not)."""
    spec = problem.spec
    clip = state_clip(spec.target, spec.rig)
    at = float(spec.target.at)
    a, b = (at, at + dt) if at + dt <= clip.duration + 1e-9 else (max(at - dt, 0.0), at)
    qa, qb = clip.sample(a), clip.sample(b)
    v = np.zeros(len(problem.goal.state.qvel))
    if b > a:
        mujoco.mj_differentiatePos(model, v, b - a, qa, qb)
    yaw = heading_of(problem.goal.state.qpos) - heading_of(clip.sample(at))
    c, s = np.cos(yaw), np.sin(yaw)
    v[:2] = c * v[0] - s * v[1], s * v[0] + c * v[1]
    return v
