"""How fast a clip state moves: the measurement the defaults policy classifies by.

A state's speed is the mean horizontal speed (m/s) of its bones (the state's body velocities,
``pipeline.clips.state_at``): a walk at 1.2 m/s measures about 1.2, an in-place walk cycle
about 0.5 (its legs swing), a standing or crouching pose or an idle clip below 0.01. Which
speed counts as moving, and what a moving transition then gets, is ``pipeline.defaults``.
"""

from __future__ import annotations

import functools

import numpy as np


@functools.lru_cache(maxsize=128)
def state_speed(rig: str, clip: str, at: float, bone_map: tuple[tuple[str, str], ...],
                window: float) -> float:
    """Mean horizontal bone speed (m/s) of a clip's state at ``at`` (s), its velocities over a
    backward window of ``window`` s."""
    from pipeline.clips import load_clip, state_at

    c = load_clip(clip, rig=rig, bone_map=dict(bone_map) or None)
    s = state_at(c, min(max(at, 0.0), c.duration), _kinematics(rig), window=window)
    return float(np.linalg.norm(s.body_vel[:, :2], axis=1).mean())


@functools.lru_cache(maxsize=4)
def _kinematics(rig: str):
    from pipeline.clips import Kinematics
    from pipeline.motion.scene import build_model
    from pipeline.rig import load_rig

    return Kinematics(load_rig(rig), build_model(rig))
