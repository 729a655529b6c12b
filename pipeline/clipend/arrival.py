"""The arrival: a clip into a moving target joins the target clip's own motion at its end.

The inertialized end (``inertialize``) takes the body onto the goal pose with the target's
velocity, bone by bone in joint space, while the leg IK holds the feet where the simulation
planted them (``feet``). Into a walk or a run that is not how the target arrives at its enter
frame: there one foot is leaving the ground at metres per second, and a foot held until the
last frame leaves it in one frame (on the studio graph's stand -> walk the left foot jumps by
4.7 m/s at the seam). So over the clip's last ``ARRIVAL_TIME`` seconds the frames are blended
into the target clip's own frames leading up to its enter time (the *run-in*: the target at
``enter - (T - t)``, placed rigidly so its enter frame is the clip's last frame), with a
quintic weight rising from 0 to 1 with zero slope and curvature at both ends: the last frame
is unchanged, and the clip arrives with the target's own frame-to-frame motion, foot phase
included. A target that does not move over that time (a still pose, ``target_moves``) is not
arrived on: its run-in is the goal pose itself.

The arrival is one of the variants the export's cut search tries at every cut
(``pipeline.export.cut``): it ships where it meets the targets the plain end misses (its blend
of a foot from rest to the target's swing adds jerk, which the plain end does not). Times in
s, positions in m.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pipeline.clipend.curves import hermite5
from pipeline.clips import state_clip
from pipeline.clips.state import place, placement_onto

ARRIVAL_TIME = 0.3  # s: the blend into the target's run-in (measured: 0.15, 0.3, 0.5)
STILL_M = 0.01  # m: a run-in whose bones move less than this is a still target's


def run_in(problem, times: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """(F, 7 + J) the target clip at ``enter - (T - t)`` for ``times`` (F,) s (T the last),
    clamped to the clip, turned about the vertical and moved so its frame at T is ``goal``'s
    root (``goal`` (7 + J,): the clip's last frame)."""
    spec = problem.spec
    clip = state_clip(spec.target, spec.rig)
    at = float(spec.target.at)
    t = np.clip(at - (float(times[-1]) - np.asarray(times, float)), 0.0, clip.duration)
    frames = np.array([clip.sample(float(x)) for x in t])
    return place(frames, *placement_onto(clip.sample(at), goal, height=True))


def arrive(model, frames: np.ndarray, times: np.ndarray, target: np.ndarray, *,
           span: float | None = None) -> np.ndarray:
    """``frames`` (F, 7 + J) with their last ``span`` s blended into ``target`` (F, 7 + J,
    the run-in), weight 0 -> 1 (quintic) at the last frame; ``model``: the rig's."""
    out = np.array(frames, dtype=float)
    T, span = float(times[-1]), ARRIVAL_TIME if span is None else span
    if len(out) < 2 or span <= 0:
        return out
    w = hermite5((np.asarray(times, float) - (T - span)) / span)[0]
    d = np.zeros(model.nv)
    for k in np.flatnonzero(w > 0):
        mujoco.mj_differentiatePos(model, d, 1.0, out[k], target[k])
        mujoco.mj_integratePos(model, out[k], d * w[k], 1.0)
    return out


def target_moves(problem, fps: float) -> bool:
    """Whether ``problem``'s target clip moves over the ``ARRIVAL_TIME`` s before its enter
    time (a bone of its run-in at ``fps`` Hz moves more than ``STILL_M``): only then is an
    arrival worth trying."""
    from pipeline.clipend.leg_ik import solver_for
    from pipeline.clipend.window import bone_offset

    times = np.arange(int(round(ARRIVAL_TIME * fps)) + 1) / fps
    frames = run_in(problem, times, problem.goal.state.qpos)
    return bone_offset(solver_for(problem.rig.name), frames[0], frames[-1]) > STILL_M
