"""The kinematic clip shipped where physics loses: an inertialized crossfade.

Over a duration T the clip plays the target clip into its enter time (placed as the goal is,
``pipeline.quality.crossfade.Placement``) plus an offset that starts as the difference to the
source at its leave time and decays to nothing (inertialization, Bollo 2016):

    q(t) = target(enter - T + t)  (+)  c(t),   u = t / T,
    c(t) = d0 (1 - h(u)) + dv0 T g(u),
    h(u) = u^3 (10 - 15 u + 6 u^2),   g(u) = u (1 - u)^3 (1 + 3 u),

with d0 = source(leave) (-) target(enter - T) and dv0 their velocity difference at t = 0 (MuJoCo
tangent vectors (6 + J,): root translation, root rotation vector, hinge angles; (+) / (-) are
``mj_integratePos`` / ``mj_differentiatePos``). So the clip starts exactly on the source's
frame with the source's velocity, and ends exactly on the target's frame at the enter time with
the target's velocity, its offset's acceleration zero at both ends: no velocity jump at either
seam, which a linear crossfade (a weight ramp) has. Velocities are one-frame differences at the
clip's frame rate, as the seam metric measures them. Frames (F, 7 + J); times in s.
"""

from __future__ import annotations

import numpy as np

from pipeline.quality.crossfade import Placement, sample_clamped

BLEND_S = 0.5  # s: the blend's length when there is no physics clip to match


def decay_bases(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quintic bases on u in [0, 1] (clipped) for the decaying offset: ``p`` goes 1 -> 0 with
    zero slope and curvature at both ends; ``v`` is 0 at both ends with slope 1 at u = 0, slope
    0 at u = 1 and zero curvature at both ends."""
    u = np.clip(np.asarray(u, float), 0.0, 1.0)
    return 1.0 - u ** 3 * (10 - 15 * u + 6 * u * u), u * (1 - u) ** 3 * (1 + 3 * u)


def _diff(model, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """qb (-) qa as a tangent vector (6 + J,) at qa."""
    import mujoco

    v = np.zeros(model.nv)
    mujoco.mj_differentiatePos(model, v, 1.0, np.asarray(qa, float), np.asarray(qb, float))
    return v


def inertialized_crossfade(model, source, leave: float, target, enter: float,
                           placement: Placement, n_frames: int, fps: float) -> np.ndarray:
    """The inertialized crossfade's frames (n_frames, 7 + J) at ``fps`` Hz (module docstring).

    model: the rig's MuJoCo model (for the tangent-space arithmetic); source, target: clips
    with ``sample(t)`` and ``duration``; leave, enter: clip times (s).
    """
    import mujoco

    n = max(int(n_frames), 1)
    T, dt = (n - 1) / fps, 1.0 / fps
    tgt = np.array([placement.apply(sample_clamped(target, enter - T + k * dt))
                    for k in range(-1, n)])  # one frame before t = 0 for its velocity
    a_prev, a0 = sample_clamped(source, leave - dt), sample_clamped(source, leave)
    if n == 1:
        return tgt[-1:]
    d0 = _diff(model, tgt[1], a0)
    dv0 = _diff(model, a_prev, a0) / dt - _diff(model, tgt[0], tgt[1]) / dt
    p, v = decay_bases(np.arange(n) / (n - 1))
    out = []
    for k in range(n):
        q = tgt[k + 1].copy()
        mujoco.mj_integratePos(model, q, d0 * p[k] + dv0 * T * v[k], 1.0)
        out.append(q)
    out[0], out[-1] = np.asarray(a0, float), tgt[-1]
    return np.array(out)
