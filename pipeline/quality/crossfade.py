"""The crossfade a user would otherwise ship: the baseline the physics clip is compared with.

Over the same duration T as the physics clip, frame k at time t = k / fps blends

    source(leave + t)  ->  target(enter - T + t)   with the linear weight w = t / T,

i.e. the source clip keeps playing past its leave time while the target clip plays into its
enter time, so the crossfade starts exactly on the source's frame at the leave time and ends
exactly on the target's frame at the enter time. The target clip is placed in the world by the
same transform as the goal (``root_offset``, ``heading``). Per frame: every hinge angle and the
root position are interpolated linearly, the root rotation by shortest-arc slerp (a hinge has
one degree of freedom, so per-joint slerp is a linear interpolation of its angle). A clip
sampled outside its time range holds its first or last frame (a target entered at 0 s stands
still in its first pose before it starts).

Everything here is numpy on generalized positions (F, 7 + J): root xyz (m), root quaternion
(w, x, y, z), hinge angles (rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.clips.clip import quat_slerp  # noqa: F401 - re-exported for the crossfade
from pipeline.clips.state import heading_of as heading
from pipeline.clips.state import place, placement_onto, quat_mul  # noqa: F401 - quat_mul re-exported


@dataclass(frozen=True)
class Placement:
    """Turn by ``yaw`` (rad) about Z through ``pivot`` (3,), then move by ``shift`` (3,) (m)."""

    yaw: float
    shift: np.ndarray
    pivot: np.ndarray

    @classmethod
    def between(cls, clip_qpos: np.ndarray, placed_qpos: np.ndarray) -> "Placement":
        """The ground-plane placement that takes a clip frame's root onto ``placed_qpos``'s root
        (same height, the heading turned): how the goal state was made from the target clip."""
        return cls(*placement_onto(clip_qpos, placed_qpos))

    def apply(self, qpos: np.ndarray) -> np.ndarray:
        """Placed copy of generalized positions (..., 7 + J)."""
        return place(qpos, self.yaw, self.shift, self.pivot)


def sample_clamped(clip, t: float) -> np.ndarray:
    """``clip.sample(t)`` with t clamped to the clip's range [0, duration] (s)."""
    return clip.sample(min(max(float(t), 0.0), clip.duration))


def blend_pose(a: np.ndarray, b: np.ndarray, w: float) -> np.ndarray:
    """(1 - w) a + w b for positions and angles, slerp for the root quaternion; a, b (7 + J,)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    out = a + w * (b - a)
    out[3:7] = quat_slerp(a[3:7], b[3:7], w)
    return out


def crossfade_frames(source, leave: float, target, enter: float, placement: Placement,
                     n_frames: int, fps: float) -> np.ndarray:
    """The crossfade's frames (n_frames, 7 + J) at ``fps`` Hz, lasting (n_frames - 1) / fps s.

    source, target: clips with ``sample(t)`` and ``duration``; leave, enter: clip times (s).
    """
    n = max(int(n_frames), 1)
    T = (n - 1) / fps
    out = []
    for k in range(n):
        t = k / fps
        w = t / T if T > 0 else 1.0
        a = sample_clamped(source, leave + t)
        b = placement.apply(sample_clamped(target, enter - T + t))
        out.append(blend_pose(a, b, w))
    return np.array(out)
