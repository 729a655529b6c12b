"""Where the clip's last frame stands on the ground for the ``planted`` end.

The clip ends exactly on the target's pose, turned as the goal transform turns it. With the
"achieved" anchor (``clip.end_pose``) it stands at the simulated root's x, y at the cut; the
goal pose's feet then stand wherever that root puts them, often 0.2-0.3 m from the simulated
feet, so the end would take a step per foot (lift-off, swing, landing) inside a clip of under
a second. The planted placement (this module) moves it instead to the x, y at which one of the
goal pose's feet stands exactly where the simulation planted it: the anchor foot, the lowest
of the feet whose lowest point is within ``CONTACT_HEIGHT`` of the ground at the cut (the one
the weight is on), matched at its front inner sole corner (the corner the end turns it about,
``contact.pivot_corner``) where the end window starts (``planted_end``; the end holds the foot
there). That foot needs no step; the other steps (or slides, if it moves under
``feet.STEP_MIN``) by the difference between the two poses' stances only, and the root's
ground offset becomes a weight shift over the planted foot, decayed by the end treatment like
every other offset. Matching both feet on average instead was measured: both feet then step
or slide, 1.4-11x the jerk of the one-foot anchor on bench quality (``docs/export.md``). With
no planted foot (the character is in the air) it is the achieved position. The pose itself and
its heading are untouched: the clip still ends on the target's pose, at a ground position the
character actually stands on.

Positions in m (world frame, Z up).
"""

from __future__ import annotations

import numpy as np

from pipeline.clipend.contact import pivot_corner, planted_feet
from pipeline.clipend.leg_ik import LegSolver
from pipeline.clipend.window import bone_offset, window_length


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
    stands exactly where the simulation has it: in ``stance_q`` (7 + J,; the pose where the
    end window starts) if the foot is planted there, else in ``cut_q``. Only qpos[0:2] change (``goal_q`` itself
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
    # heading turns about it without sliding (``feet.FootPath``)
    goal[:2] += (pw + rw @ c)[:2] - (pg + rg @ c)[:2]
    return goal


def planted_end(solver: LegSolver, frames: np.ndarray, times: np.ndarray,
                goal_q: np.ndarray) -> tuple[np.ndarray, float]:
    """The "planted" end's goal pose (7 + J,) and window (s) for the simulated motion
    ``frames`` (F, 7 + J) at ``times`` (F,) s ending near ``goal_q`` (7 + J,): placed on the
    anchor foot at the cut to size the window, then on that foot where the window starts (the
    end holds a foot planted there, ``inertialize.inertialize(hold_feet=True)``)."""
    T = float(times[-1])
    first = planted_placement(solver, frames[-1], goal_q)
    W = window_length(max(bone_offset(solver, frames[-1], first), 1e-3), T)
    k0 = min(int(np.searchsorted(times, T - W, side="right")), len(frames) - 1)
    return planted_placement(solver, frames[-1], goal_q, stance_q=frames[k0]), W
