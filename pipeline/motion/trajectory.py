"""The exported transition clip (DESIGN §7, thesis 8.3).

The cut trajectory (simulated frames up to i_max) resampled at the export frame rate, its last
``BLEND_TIME`` seconds blended linearly into the goal pose, so the clip ends exactly on the
target clip's frame at its enter time (placed by the goal transform).
"""

from __future__ import annotations

import numpy as np

from pipeline.clips.clip import Clip, quat_slerp

BLEND_TIME = 0.2  # s


def blend_weight(t: np.ndarray, end: float, blend: float = BLEND_TIME) -> np.ndarray:
    """0 before ``end - blend``, rising linearly to 1 at ``end`` (times in s)."""
    if blend <= 0:
        return (t >= end).astype(float)
    return np.clip((t - (end - blend)) / blend, 0.0, 1.0)


def transition_clip(problem, x: np.ndarray, *, fps: float = 30.0, name: str = "transition") -> Clip:
    """The transition clip for parameters x: frames at ``fps`` Hz from the leave time (t = 0)
    to the cut (t_max, rounded up to a whole frame), ending exactly on the goal pose."""
    rollout = problem.simulate(np.asarray(x, dtype=float)[None])[0]
    result = problem.score(rollout)
    i_max = result.i_max if result.ok else 0
    sim = Clip(name, problem.rig.name, 1.0 / problem.frame_dt, rollout.qpos[: i_max + 1])
    # whole frames at fps: the clip lasts the cut time rounded up to a frame
    n = int(np.ceil(sim.duration * fps - 1e-9)) + 1
    times = np.arange(n) / fps
    frames = np.array([sim.sample(min(t, sim.duration)) for t in times])
    goal = problem.goal.state.qpos
    end = times[-1]
    w = blend_weight(times, end, min(BLEND_TIME, end))
    out = frames + w[:, None] * (goal - frames)
    for i, wi in enumerate(w):
        out[i, 3:7] = quat_slerp(frames[i, 3:7], goal[3:7], float(wi))
    out[-1] = goal
    notes = {"fitness": result.fitness, "i_max": result.i_max, "t_max": result.t_max}
    return Clip(name, problem.rig.name, fps, out, source="simulation", notes=notes)
