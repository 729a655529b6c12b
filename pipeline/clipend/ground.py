"""No body below the ground in the exported clip: one measure of "below" and one pass that
pushes frames above it.

MuJoCo's contacts are soft: a catching step out of a walk lands 7-13 mm into the floor for a
frame or a few, and the exported clip would show it (the shipping targets allow at most 5 mm,
``docs/export.md``). A frame's floor is the ground, z = 0, or the simulated frame's own lowest
point if that was already below (``floors``); ``below`` says how far a pose is under it.
``push_above`` is the pass that raises frames: each frame it applies to is raised by its depth
below its floor, the raises smoothed without being made smaller (``curves.envelope``) and
weighted per frame. Only heights change: ground-plane motion, and so foot sliding, stays as it
was.

Used by the end window's guard (``inertialize.plant_feet``: ``below`` frame by frame while it
solves the legs, then ``raise_window`` for what the fade-in left below) and, for the
``planted`` end, over the whole clip (``lift_above_ground``): every frame but the first (the
source's pose, the seam into the clip) and the last (the goal's pose, which the clip must end
on exactly), the raises faded in over ``LIFT_START`` frame after the first (the simulation's
first landing sinks there; a longer fade left 7-17 mm of it below the ground on the studio
graph) and out over ``LIFT_SMOOTHING`` frames before the last.
Positions in m.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pipeline.clipend.curves import envelope, hermite5

if TYPE_CHECKING:
    from pipeline.clipend.leg_ik import LegSolver

GUARD_SMOOTHING = 3  # frames either side over which the end window's height changes are smoothed
LIFT_SMOOTHING = 5  # frames either side of the whole clip's lift (1/6 s at 30 Hz)
# frames over which the lift fades in after the first frame: the simulation's first landing
# sinks within 1-4 frames (out of a walk or a run: 7-17 mm at frames 1-3 on the studio graph),
# inside a fade of LIFT_SMOOTHING frames, which left most of it below the ground
LIFT_START = 1


def floors(solver: LegSolver, sim: np.ndarray) -> np.ndarray:
    """(F,) the lowest each frame may go (m): the ground, or the simulated frame's own lowest
    point (``sim`` (F, 7 + J)) where that was already below it."""
    return np.array([min(0.0, solver.lowest_point(q)) for q in sim])


def below(solver: LegSolver, q: np.ndarray, floor: float = 0.0) -> float:
    """How far (m) the lowest point of pose ``q`` (7 + J,) is below ``floor`` (negative: above)."""
    return floor - solver.lowest_point(q)


def push_above(solver: LegSolver, frames: np.ndarray, weight: np.ndarray, *, smoothing: int,
               floor: np.ndarray | None = None) -> np.ndarray:
    """``frames`` (F, 7 + J) with the root raised where a body is below its floor (F,; None:
    the ground), the raises smoothed over +-``smoothing`` frames and scaled by ``weight``
    (F,): a copy, or ``frames`` itself when no frame with a weight is below (by over 1 um)."""
    dz = np.zeros(len(frames))
    for k in np.flatnonzero(np.asarray(weight) > 0):
        base = 0.0 if floor is None else floor[k]
        dz[k] = max(0.0, below(solver, frames[k], base))
    if not np.any(dz > 1e-6):
        return frames
    out = np.array(frames, dtype=float, copy=True)
    out[:, 2] += envelope(dz, smoothing) * weight
    return out


def lift_above_ground(solver: LegSolver, frames: np.ndarray) -> np.ndarray:
    """``frames`` (F, 7 + J) with the root raised where a body is below the ground, the first
    and last frame kept (a copy, or ``frames`` itself when nothing is below)."""
    return push_above(solver, frames, lift_weight(len(frames)), smoothing=LIFT_SMOOTHING)


def lift_weight(n: int, *, start: int | None = None, end: int = LIFT_SMOOTHING) -> np.ndarray:
    """(n,) the lift's weight per frame: 0 at the first and the last frame, rising to 1 over
    ``start`` frames after the first (``LIFT_START``) and falling over ``end`` frames before
    the last (quintic ramps, ``curves.hermite5``)."""
    start = LIFT_START if start is None else start
    k = np.arange(n, dtype=float)
    s, e = (max(1, min(h, (n - 1) // 2)) for h in (start, end))
    return hermite5(k / s)[0] * hermite5((n - 1 - k) / e)[0]


def raise_window(solver: LegSolver, floor: np.ndarray, out: np.ndarray,
                 frames: np.ndarray) -> None:
    """Raise, in place, any of ``out``'s ``frames`` (indices) still below its ``floor`` (F,)
    after the end's fade-in or the guard's lowering for a foot out of reach."""
    out[:] = push_above(solver, out, np.isin(np.arange(len(out)), frames),
                        smoothing=GUARD_SMOOTHING, floor=floor)
