"""Putting an imported clip on the ground (docs/clips.md, "Ground").

Two changes to the root's height, nothing else:

1. one constant (``ground_shift``): the clip moved so its lowest foot point is at z = 0 in the
   5th-percentile frame, robust to a frame or two where a foot dips;
2. per frame (``sinking_bumps``, ``lift_at``): the frames whose feet still sink below the ground (the dips the
   constant ignored: a hand-keyed toe, a mocap glitch) lifted out of it, each lift eased in and
   out over ``LIFT_EASE_S`` on either side (a raised-cosine bump of the frame's depth; where
   bumps overlap the larger wins), so no frame of an imported clip sinks into the floor and the
   lift adds no kink to the root's path.

The clip's ``notes["retarget"]`` keep both (``ground_shift_m``; ``ground_lift``: the import's
``fps`` and its bumps as ``[frame, depth_m]``), so ``ground_offset`` gives the whole height
change at any clip time and an export onto the file's own skeleton undoes exactly what the
import did.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pipeline.rig import Rig

LIFT_EASE_S = 0.1  # s, half-width of a lift's bump: a 8 mm lift over 0.1 s moves the root 8 cm/s


def lowest_points(rig: Rig, qpos: np.ndarray) -> np.ndarray:
    """Each frame's lowest foot point (m, world z), shape (F,), for ``qpos`` (F, 7 + J)."""
    from pipeline.clips.authored import lowest_foot_point

    model = rig.base_model()
    data = mujoco.MjData(model)
    low = np.empty(len(qpos))
    for i, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        low[i] = lowest_foot_point(rig, model, data)
    return low


def ground_shift(low: np.ndarray) -> float:
    """The height change (m) putting the 5th-percentile frame's lowest foot point at z = 0."""
    return float(-np.percentile(low, 5.0))


def sinking_bumps(low: np.ndarray) -> list[list[float]]:
    """``[frame, depth_m]`` for every frame whose lowest point ``low`` (F,) is below z = 0."""
    frames = np.flatnonzero(low < 0.0)
    return [[int(f), round(float(-low[f]), 6)] for f in frames]


def lift_at(bumps: list[list[float]], frames: np.ndarray, fps: float) -> np.ndarray:
    """The per-frame lift (m) of ``bumps`` at (fractional) ``frames`` (T,): shape (T,).

    Each bump is ``depth * (1 + cos(pi d / w)) / 2`` within ``w = LIFT_EASE_S * fps`` frames of
    its frame (``d`` frames away), so the lift at a bump's frame is at least its depth."""
    frames = np.asarray(frames, dtype=float)
    lift = np.zeros(frames.shape)
    width = max(LIFT_EASE_S * fps, 1.0)
    for frame, depth in bumps:
        d = np.abs(frames - frame) / width
        lift = np.maximum(lift, np.where(d < 1.0, depth * 0.5 * (1.0 + np.cos(np.pi * d)), 0.0))
    return lift


def ground_offset(clip, times: np.ndarray) -> np.ndarray:
    """The import's height change (m) at clip ``times`` (T,): the constant shift plus the lift,
    interpolated between the import's frames as ``Clip.sample`` interpolates the root (also
    right for a resampled clip). 0 for a clip that was not retargeted (built-in, authored)."""
    notes = clip.notes.get("retarget", {})
    times = np.asarray(times, dtype=float)
    shift = float(notes.get("ground_shift_m", 0.0))
    lift = notes.get("ground_lift") or {}
    if not lift.get("frames"):
        return np.full(times.shape, shift)
    fps = float(lift["fps"])
    n = int(round(clip.duration * fps)) + 1
    per_frame = lift_at(lift["frames"], np.arange(n), fps)
    return shift + np.interp(np.clip(times * fps, 0.0, n - 1), np.arange(n), per_frame)
