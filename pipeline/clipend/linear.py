"""The thesis's end (its section 8.3): the last ``BLEND_TIME`` seconds blended linearly onto
the goal pose, in joint space (root rotation by slerp).

It keeps the position continuous but not the velocity, and a body that fell 17 cm short is
dragged there in 0.2 s, feet and all; kept for the thesis manifests and for comparison.
"""

from __future__ import annotations

import numpy as np

from pipeline.clips.clip import quat_slerp

BLEND_TIME = 0.2  # s


def blend_weight(t: np.ndarray, end: float, blend: float = BLEND_TIME) -> np.ndarray:
    """0 before ``end - blend``, rising linearly to 1 at ``end`` (times in s)."""
    if blend <= 0:
        return (t >= end).astype(float)
    return np.clip((t - (end - blend)) / blend, 0.0, 1.0)


def linear_end(frames: np.ndarray, times: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The last ``BLEND_TIME`` s of ``frames`` (F, 7 + J) at ``times`` (F,) blended onto
    ``goal`` (7 + J,); the last frame is ``goal``."""
    end = times[-1]
    w = blend_weight(times, end, min(BLEND_TIME, end))
    out = frames + w[:, None] * (goal - frames)
    for i, wi in enumerate(w):
        out[i, 3:7] = quat_slerp(frames[i, 3:7], goal[3:7], float(wi))
    out[-1] = goal
    return out
