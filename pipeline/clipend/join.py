"""Joining two clips at a shared pose: the frames around the seam re-drawn with continuous
acceleration.

Two clips that meet at one pose with one velocity (the first ends exactly on the second's
start, ``pipeline.export.via``) are continuous in position and velocity but not in
acceleration: the first arrives still decelerating the way its simulation was, the second
leaves as its simulation starts. A third difference sees that step at once (on the studio
graph's crouch -> stand -> Sitting, 10-20x the clip's mean squared jerk on the three frames
across the seam). ``smooth_seam`` replaces the ``half`` frames on each side of the seam by the
quintic that matches both sides' position, velocity and acceleration where it starts and ends,
so the step is spread over the window. Generalized positions (F, 7 + J) as everywhere; the
root's rotation is interpolated in MuJoCo's tangent space about the window's first frame.
"""

from __future__ import annotations

import mujoco
import numpy as np

SEAM_HALF = 0.15  # s on each side of the seam


def quintic(u: np.ndarray) -> np.ndarray:
    """(6, n) bases on u (n,) in [0, 1] for p0, v0, a0, p1, v1, a1 (velocities times the
    span, accelerations times its square)."""
    u = np.asarray(u, float)
    u2, u3, u4, u5 = u ** 2, u ** 3, u ** 4, u ** 5
    return np.array([1 - 10 * u3 + 15 * u4 - 6 * u5, u - 6 * u3 + 8 * u4 - 3 * u5,
                     0.5 * u2 - 1.5 * u3 + 1.5 * u4 - 0.5 * u5, 10 * u3 - 15 * u4 + 6 * u5,
                     -4 * u3 + 7 * u4 - 3 * u5, 0.5 * u3 - u4 + 0.5 * u5])


def smooth_seam(model, frames: np.ndarray, seam: int, *, fps: float,
                half: float = SEAM_HALF) -> np.ndarray:
    """``frames`` (F, 7 + J) with frames seam - h .. seam + h (h = ``half`` s in frames, as
    many as both sides have) re-drawn as the quintic matching the frames just outside; the
    others, the first and the last frame unchanged. ``model``: the rig's MuJoCo model."""
    out = np.array(frames, dtype=float)
    h = min(int(round(half * fps)), seam - 1, len(out) - 2 - seam)
    if h < 2:
        return out
    k0, k1 = seam - h, seam + h
    ref = out[k0].copy()
    tang = {}  # tangents about ref of the frames just outside and at the window's ends
    for k in (k0 - 1, k0 + 1, k1 - 1, k1, k1 + 1):
        v = np.zeros(model.nv)
        mujoco.mj_differentiatePos(model, v, 1.0, ref, out[k])
        tang[k] = v
    tang[k0] = np.zeros(model.nv)
    dt = 1.0 / fps
    vel = {k: (tang[k + 1] - tang[k - 1]) / (2 * dt) for k in (k0, k1)}
    acc = {k: (tang[k + 1] - 2 * tang[k] + tang[k - 1]) / dt ** 2 for k in (k0, k1)}
    span = (k1 - k0) * dt
    u = (np.arange(k0 + 1, k1) - k0) / (k1 - k0)
    b = quintic(u)  # (6, n)
    coef = np.array([tang[k0], vel[k0] * span, acc[k0] * span ** 2,
                     tang[k1], vel[k1] * span, acc[k1] * span ** 2])  # (6, nv)
    for i, k in enumerate(range(k0 + 1, k1)):
        q = ref.copy()
        mujoco.mj_integratePos(model, q, b[:, i] @ coef, 1.0)
        out[k] = q
    return out
