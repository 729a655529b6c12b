"""Where the clip's last frame stands on the ground: the "planted" placement (issue 12).

The clip ends exactly on the target's pose, turned as the goal transform turns it. Its ground
position (x, y) is a choice (``clip.ANCHORS``):

- ``"achieved"``: the simulated root's x, y at the cut. The goal pose's feet then stand
  wherever that root puts them, often 0.2-0.3 m from the simulated feet, so the end has to take
  a step per foot (lift-off, swing, landing) inside a clip of under a second.
- ``"planted"`` (this module): the x, y at which one of the goal pose's feet stands exactly
  where the simulation planted it: the anchor foot, the lowest of the feet whose lowest point
  is within ``CONTACT_HEIGHT`` of the ground at the cut (the one the weight is on), matched at
  its front inner sole corner (the corner the end turns it about, ``pivot_corner``) where the
  end window starts (``planted_end``; the end holds the foot there). That foot needs no step;
  the other steps (or slides, if it moves under ``inertialize.STEP_MIN``) by the difference
  between the two poses' stances only, and the root's ground offset becomes a weight shift over
  the planted foot, decayed by the end treatment like every other offset. Matching both feet on
  average instead was measured: both feet then step or slide, 1.4-11x the jerk of the one-foot
  anchor on bench quality (``docs/export.md``). With no planted foot (the character is in the
  air) it is the achieved position. The pose itself and its heading are untouched: the clip still
  ends on the target's pose, at a ground position the character actually stands on.

Positions in m (world frame, Z up).
"""

from __future__ import annotations

import numpy as np

from pipeline.clipend.leg_ik import LegSolver

CONTACT_HEIGHT = 0.02  # m: a foot this close to the ground is planted (as reports.metrics)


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


def yaw_turn(vec: np.ndarray, angle: float) -> np.ndarray:
    """``vec`` (3,) turned by ``angle`` (rad) about the vertical."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * vec[0] - s * vec[1], s * vec[0] + c * vec[1], vec[2]])


def heading_change(a: np.ndarray, b: np.ndarray) -> float:
    """The turn (rad, in (-pi, pi]) about the vertical from direction ``a`` (3,) to ``b``."""
    d = np.arctan2(b[1], b[0]) - np.arctan2(a[1], a[0])
    return float((d + np.pi) % (2 * np.pi) - np.pi)


def anchor_foot(solver: LegSolver, cut_q: np.ndarray) -> int | None:
    """Index into ``solver.legs`` of the foot the placement keeps exactly: the lowest of the
    feet planted in pose ``cut_q`` (7 + J,), the one the body's weight is most surely on;
    None when no foot is planted."""
    feet = planted_feet(solver, cut_q)
    if not feet:
        return None
    low = [solver.lowest_foot_point(solver.legs[i], *solver.foot_frame(cut_q, solver.legs[i]))
           for i in feet]
    return feet[int(np.argmin(low))]


def planted_placement(solver: LegSolver, cut_q: np.ndarray, goal_q: np.ndarray, *,
                      stance_q: np.ndarray | None = None) -> np.ndarray:
    """``goal_q`` (7 + J,) moved on the ground plane so that its anchor foot's pivot corner
    (``anchor_foot`` of the simulated pose at the cut ``cut_q`` (7 + J,); ``pivot_corner``)
    stands exactly where the simulation has it: in ``stance_q`` (7 + J,; the pose where the end window starts) if
    the foot is planted there, else in ``cut_q``. Only qpos[0:2] change (``goal_q`` itself
    when no foot is planted at the cut)."""
    goal = np.array(goal_q, dtype=float)
    i = anchor_foot(solver, cut_q)
    if i is None:
        return goal
    where = cut_q
    if stance_q is not None and i in planted_feet(solver, stance_q):
        where = stance_q
    leg = solver.legs[i]
    (pw, rw), (pg, rg) = solver.foot_frame(where, leg), solver.foot_frame(goal, leg)
    c = pivot_corner(solver, leg, pw, rw, np.asarray(where[:2]))
    # the corner the foot turns about stands where it stood: a foot that only changes its
    # heading turns about it without sliding (inertialize._FootPath)
    goal[:2] += (pw + rw @ c)[:2] - (pg + rg @ c)[:2]
    return goal


def planted_end(solver: LegSolver, frames: np.ndarray, times: np.ndarray,
                goal_q: np.ndarray) -> tuple[np.ndarray, float]:
    """The "planted" end's goal pose (7 + J,) and window (s) for the simulated motion
    ``frames`` (F, 7 + J) at ``times`` (F,) s ending near ``goal_q`` (7 + J,): placed on the
    anchor foot at the cut to size the window, then on that foot where the window starts (the
    end holds a foot planted there, ``inertialize.inertialize(hold_feet=True)``)."""
    from pipeline.clipend.inertialize import _bone_offset, window_length

    T = float(times[-1])
    first = planted_placement(solver, frames[-1], goal_q)
    W = window_length(max(_bone_offset(solver, frames[-1], first), 1e-3), T)
    k0 = min(int(np.searchsorted(times, T - W, side="right")), len(frames) - 1)
    return planted_placement(solver, frames[-1], goal_q, stance_q=frames[k0]), W
