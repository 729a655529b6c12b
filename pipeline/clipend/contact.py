"""Which feet stand on the ground, and the corner a standing foot turns about.

One contact height for the whole project: the end of a clip holds the feet within it, and the
report's foot-sliding metric (``pipeline.quality.metrics``) counts the corners within it as
grounded.
Positions in m (world frame, Z up).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pipeline.clipend.leg_ik import LegSolver

CONTACT_HEIGHT = 0.02  # m: a foot (or a foot corner) this close to the ground is planted


def planted_feet(solver: LegSolver, qpos: np.ndarray) -> list[int]:
    """Indices into ``solver.legs`` of the feet of pose ``qpos`` (7 + J,) on the ground."""
    out = []
    for i, leg in enumerate(solver.legs):
        p, r = solver.foot_frame(qpos, leg)
        if solver.lowest_foot_point(leg, p, r) <= CONTACT_HEIGHT:
            out.append(i)
    return out


def pivot_corner(solver: LegSolver, leg, origin: np.ndarray, rot: np.ndarray,
                 root_xy: np.ndarray) -> np.ndarray:
    """(3,) the corner (in the foot's own frame, m) a planted foot at (origin (3,), rot
    (3, 3)) turns about: of its bottom corners (within 5 mm of its lowest), a front one (the
    ball of the foot), the inner one (nearest the root's ground position ``root_xy`` (2,))."""
    corners = solver.foot_corners(leg)
    world = origin + corners @ rot.T
    bottom = np.flatnonzero(world[:, 2] <= world[:, 2].min() + 0.005)
    front = bottom[corners[bottom, 0] >= corners[bottom, 0].max() - 1e-9]
    inner = front[np.argmin(np.linalg.norm(world[front, :2] - root_xy, axis=1))]
    return corners[inner]
