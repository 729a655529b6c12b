"""The simulated motion sampled at the exported clip's frames, before any end treatment.

The clip lasts the cut time rounded up to a whole frame at its frame rate. Two readings of
the part past the cut (under a frame): ``simulated_frames`` holds the cut pose (the linear
end), ``sim_frames`` goes on at the cut's velocity (the inertialized ends: rounding never
stops the body for a frame). Times in s.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pipeline.clips.clip import Clip


def simulated_frames(sim: Clip, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """The clip's times (F,) s and the simulated motion ``sim`` at them (F, 7 + J): whole
    frames at ``fps``, lasting the cut time rounded up to a frame (past the cut, less than a
    frame, the cut pose is held)."""
    n = int(np.ceil(sim.duration * fps - 1e-9)) + 1
    times = np.arange(n) / fps
    return times, np.array([sim.sample(min(t, sim.duration)) for t in times])


def sim_frames(m, sim: Clip, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The simulated motion at ``times`` (F, 7 + J) and its velocity at the cut (6 + J,) on
    model ``m``; past the cut the motion goes on at the cut's velocity."""
    v_end = np.zeros(m.nv)
    if sim.n_frames >= 2:
        mujoco.mj_differentiatePos(m, v_end, 1.0 / sim.fps, sim.qpos[-2], sim.qpos[-1])
    frames = []
    for t in np.asarray(times, float):
        q = sim.sample(min(t, sim.duration)).astype(float)
        if t > sim.duration:
            mujoco.mj_integratePos(m, q, v_end, t - sim.duration)
        frames.append(q)
    return np.array(frames), v_end
