"""Did the character fall? (the yardstick for transitions out of moving clips, docs/moving.md)

A simulated clip *falls* when, on any of its frames up to the cut,

- a bone body other than the feet touches the ground or an obstacle (the hands too are allowed
  when the goal pose puts a hand within ``HAND_REACH`` of the ground, i.e. the target needs
  them; and so is any bone that touches the world within ``SUPPORT_S`` of the start: what the
  start pose rests on, such as a seated start's thighs landing on the state's own seat
  (``pipeline.motion.props``) from the few millimetres above it, is its support, not a fall), or
- the hips are below ``HIPS_FRACTION`` (60%) of the standing height, unless the target itself is
  lower, in which case below ``LOW_TARGET_FRACTION`` of the target's hips height.

The standing height is the higher of the start's and the goal's hips height (m). Pure functions
on arrays (F frames, B bone bodies), so they serve the problem's rollouts, ``bench moving``
and ``bench quality`` alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

HIPS_FRACTION = 0.6
LOW_TARGET_FRACTION = 0.8
HAND_REACH = 0.1  # m
SUPPORT_S = 0.1  # s: what touches the world this soon after the start is the start's support


@dataclass(frozen=True)
class Fall:
    """fell; why ("" if not); the first frame that fell (-1); the lowest hips height (m) and
    the threshold it was held to (m)."""

    fell: bool
    reason: str
    frame: int
    min_hips: float
    threshold: float


def hips_threshold(start_hips: float, goal_hips: float) -> float:
    """The hips height (m) below which the character counts as fallen."""
    standing = max(start_hips, goal_hips)
    if goal_hips >= HIPS_FRACTION * standing:
        return HIPS_FRACTION * standing
    return LOW_TARGET_FRACTION * goal_hips


def allowed_contacts(bone_names: tuple[str, ...], feet: tuple[str, ...],
                     goal_body_pos: np.ndarray) -> np.ndarray:
    """(B,) bool: the bones that may touch the world. goal_body_pos (B, 3) world m."""
    allowed = np.array([n in feet for n in bone_names])
    for k, name in enumerate(bone_names):
        if name.endswith("Hand") and goal_body_pos[k, 2] < HAND_REACH:
            allowed[k] = True
    return allowed


def check_fall(hips_z: np.ndarray, touching: np.ndarray, allowed: np.ndarray,
               threshold: float, names: tuple[str, ...] = ()) -> Fall:
    """hips_z (F,) m; touching (F, B) bool; allowed (B,) bool; threshold (m)."""
    bad = touching & ~allowed
    low = hips_z < threshold
    hit = np.flatnonzero(bad.any(axis=1) | low)
    min_hips = float(hips_z.min()) if len(hips_z) else float("nan")
    if not len(hit):
        return Fall(False, "", -1, min_hips, threshold)
    f = int(hit[0])
    if low[f]:
        why = f"hips at {hips_z[f]:.2f} m, below {threshold:.2f} m"
    else:
        bones = [names[b] if names else str(b) for b in np.flatnonzero(bad[f])]
        why = f"{', '.join(bones)} touched the ground"
    return Fall(True, why, f, min_hips, threshold)


def rollout_fall(problem, rollout, last: int | None = None) -> Fall:
    """``check_fall`` on a problem's rollout, frames 0..last (default: all)."""
    end = len(rollout.times) if last is None else last + 1
    rig, goal = problem.rig, problem.goal.state
    allowed = allowed_contacts(rig.bone_names, tuple(rig.feet), goal.body_pos)
    times = np.asarray(rollout.times[:end])
    settle = times <= times[0] + SUPPORT_S if len(times) else np.zeros(0, bool)
    if settle.any():  # what the start rests on (a seat) is its support
        allowed = allowed | np.asarray(rollout.touching[:end])[settle].any(axis=0)
    threshold = hips_threshold(float(problem.start.body_pos[0, 2]), float(goal.body_pos[0, 2]))
    return check_fall(rollout.body_pos[:end, 0, 2], rollout.touching[:end], allowed, threshold,
                      rig.bone_names)
