"""No body below the ground in the exported clip (issue 12: "no foot and no body below the
ground, ever"), for the ``planted`` end.

MuJoCo's contacts are soft: a catching step out of a walk lands 7-13 mm into the floor for a
frame or a few, and the exported clip would show it (DESIGN §14 asks for at most 5 mm). Every
frame but the first (the source's pose, the seam into the clip) and the last (the goal's pose,
which the clip must end on exactly) is raised by the depth of its lowest point below z = 0;
the raises are smoothed over +-``LIFT_SMOOTHING`` frames without being made smaller
(``inertialize.envelope``) and faded to zero towards both ends, so the lift adds no kink of
its own. Only heights change: ground-plane motion, and so foot sliding, stays the
simulation's. Positions in m.
"""

from __future__ import annotations

import numpy as np

from pipeline.clipend.inertialize import envelope, hermite5
from pipeline.clipend.leg_ik import LegSolver

LIFT_SMOOTHING = 5  # frames either side (1/6 s at 30 Hz)


def lift_above_ground(solver: LegSolver, frames: np.ndarray) -> np.ndarray:
    """``frames`` (F, 7 + J) with the root raised where a body is below the ground (a copy)."""
    n = len(frames)
    if n < 3:
        return frames
    dz = np.array([max(0.0, -solver.lowest_point(q)) for q in frames])
    dz[0] = dz[-1] = 0.0  # the source's and the goal's own poses stay as they are
    if not np.any(dz > 1e-6):
        return frames
    out = np.array(frames, dtype=float, copy=True)
    out[:, 2] += envelope(dz, LIFT_SMOOTHING) * end_taper(n, LIFT_SMOOTHING)
    return out


def end_taper(n: int, half: int) -> np.ndarray:
    """(n,) weights: 0 at both ends, rising to 1 over ``half`` frames (quintic, no kink)."""
    k = np.arange(n, dtype=float)
    span = max(1, min(half, (n - 1) // 2))
    return hermite5(k / span)[0] * hermite5((n - 1 - k) / span)[0]
