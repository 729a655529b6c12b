"""How fast a clip state moves: the measurement the defaults policy classifies by.

A transition out of (or into) a moving state gets the moving defaults (the balance layer, the
crossfade guess, ...; ``docs/moving.md``). What makes a state moving is the motion a body
carries through it: the root travelling (a walk: 1.2 m/s) or the feet swinging (an in-place
walk cycle: its root stays within 0.06 m/s while its feet reach 4.6 m/s). One instant of the
mean bone speed is not that: the last frames of RobotExpressive's Sitting settle onto the
seat, but a 0.2 s backward difference at 0.4 s (the clip is 0.42 s long) still sees the drop
into the seat, 0.68 m/s.

``motion_speed`` samples the clip every ``STEP`` s over ``[at - WINDOW, at + WINDOW]`` (clamped
to the clip), takes at each sample the larger of the root's horizontal speed and the mean
horizontal speed of the feet (central differences of the sampled poses, one-sided at the clip's
ends), and returns the median over the window: a speed the state keeps, not a peak of one
instant. Which speed counts as moving (0.25 m/s), and what a moving transition then gets, is
``pipeline.defaults``. Measured on the studio graph's states
(m/s; the instant mean bone speed before it in brackets): stand 0.004 (0.007), crouch 0.001
(0.001), RobotExpressive Idle@0 0.02 (0.01), Sitting@0.4 0.07 (0.68): still; the built-in
walk@0.8 2.1 (1.2), the CMU walk@1.5 1.8 (1.2), RobotExpressive Walking@0.5 1.0 (0.51),
Running@0.21 3.8 (0.47): moving. A wider window reaches back into the Sitting's drop (0.34 m/s
at 0.15 s, 0.68 at 0.2). Positions in m, times in s.
"""

from __future__ import annotations

import functools

import numpy as np

WINDOW = 0.1  # s: half-width of the window around the state's time
STEP = 1.0 / 60.0  # s: the window's sampling step


def window_times(at: float, duration: float, *, window: float = WINDOW,
                 step: float = STEP) -> np.ndarray:
    """(N,) sample times (s) covering [at - window, at + window] within [0, duration]."""
    lo, hi = max(at - window, 0.0), min(at + window, duration)
    n = max(2, int(round((hi - lo) / step)) + 1)
    return np.linspace(lo, hi, n) if hi > lo else np.array([lo, lo])


def root_and_feet_speeds(body_pos: np.ndarray, times: np.ndarray,
                         feet: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(N,), (N,) per sample: the root's horizontal speed and the mean horizontal speed of the
    ``feet`` (m/s). body_pos (N, B, 3) m at ``times`` (N,) s; bone 0 is the root. Zero when the
    times do not advance (a clip of one instant)."""
    if times[-1] <= times[0]:
        return np.zeros(len(times)), np.zeros(len(times))
    vel = np.gradient(body_pos[..., :2], times, axis=0)  # (N, B, 2)
    speed = np.linalg.norm(vel, axis=-1)
    return speed[:, 0], speed[:, feet].mean(axis=1)


def frame_speeds(body_pos: np.ndarray, times: np.ndarray, feet: list[int]) -> np.ndarray:
    """(N,) per sample: max(root horizontal speed, mean horizontal speed of the ``feet``)."""
    return np.maximum(*root_and_feet_speeds(body_pos, times, feet))


def window_speeds(clip, at: float, kin, feet: list[int], *,
                  window: float = WINDOW) -> tuple[float, float]:
    """The state's (motion speed, root speed) in m/s: the medians of ``frame_speeds`` and of
    the root's horizontal speed over the window around ``at`` (s) of ``clip``; ``kin`` gives
    body positions (``pipeline.clips.Kinematics``), ``feet`` the foot bones' indices. A walk's
    root travels (about its motion speed); an in-place cycle's does not (0.06 m/s)."""
    t = window_times(min(max(at, 0.0), clip.duration), clip.duration, window=window)
    pos = np.array([kin.body_pos(clip.sample(float(ti))) for ti in t])
    root, feet_speed = root_and_feet_speeds(pos, t, feet)
    return float(np.median(np.maximum(root, feet_speed))), float(np.median(root))


def motion_speed(clip, at: float, kin, feet: list[int], *, window: float = WINDOW) -> float:
    """The state's motion speed (m/s): the first of ``window_speeds``."""
    return window_speeds(clip, at, kin, feet, window=window)[0]


@functools.lru_cache(maxsize=128)
def state_speeds(rig: str, clip: str, at: float,
                 bone_map: tuple[tuple[str, str], ...]) -> tuple[float, float]:
    """``window_speeds`` (motion, root; m/s) of a clip's state at ``at`` (s)."""
    from pipeline.clips import load_clip

    c = load_clip(clip, rig=rig, bone_map=dict(bone_map) or None)
    kin, feet = _kinematics(rig)
    return window_speeds(c, at, kin, feet)


def state_speed(rig: str, clip: str, at: float, bone_map: tuple[tuple[str, str], ...]) -> float:
    """``motion_speed`` (m/s) of a clip's state at ``at`` (s)."""
    return state_speeds(rig, clip, at, bone_map)[0]


@functools.lru_cache(maxsize=4)
def _kinematics(rig: str):
    from pipeline.clips import Kinematics
    from pipeline.motion.scene import build_model
    from pipeline.rig import load_rig

    r = load_rig(rig)
    return Kinematics(r, build_model(rig)), [r.bone_names.index(f) for f in r.feet]
