"""The offset between the simulated end pose and the goal pose, and the end window it sets.

The correction that takes the simulation onto the goal pose runs over the clip's last W
seconds; the quintic's peak speed is 1.875 |d| / W, so W = 1.875 * (largest bone displacement,
m) / ``PEAK_SPEED``, within [``MIN_WINDOW``, ``MAX_WINDOW``] and never longer than the clip.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
    from pipeline.clipend.leg_ik import LegSolver

PEAK_SPEED = 0.6  # m/s: the correction's peak bone speed that sets the window length
MIN_WINDOW = 0.2  # s
MAX_WINDOW = 1.0  # s


def window_length(offset_m: float, duration: float) -> float:
    """End window (s) for a largest bone displacement ``offset_m`` (m), 0 for no offset."""
    if offset_m <= 0 or duration <= 0:
        return 0.0
    w = float(np.clip(1.875 * offset_m / PEAK_SPEED, MIN_WINDOW, MAX_WINDOW))
    return min(w, duration)


def pose_difference(m, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """qb - qa as a MuJoCo tangent vector (6 + J,) at qa (model ``m``)."""
    v = np.zeros(m.nv)
    mujoco.mj_differentiatePos(m, v, 1.0, np.asarray(qa, float), np.asarray(qb, float))
    return v


def bone_offset(solver: LegSolver, qa: np.ndarray, qb: np.ndarray) -> float:
    """Largest bone displacement (m) between two poses (7 + J,)."""
    solver.pose(qa)
    a = solver.data.xpos[solver.bones].copy()
    solver.pose(qb)
    return float(np.linalg.norm(solver.data.xpos[solver.bones] - a, axis=1).max())
