"""The ``planted`` end (the default): the inertialized end onto the goal pose placed on the
foot the simulation planted, the feet held, the root's ground velocity brought to the goal's,
then the whole clip lifted above the ground.

Compared with ``inertialize`` alone: the goal pose is placed where its anchor foot stands
exactly on the simulation's planted foot when the window starts (``placement``: no step for
that foot, the root's ground offset a weight shift); the window is sized from the offset to
that placement; feet planted when the window starts are held there (``hold_feet``); the IK and
the guard fade in over ``inertialize.RAMP_TIME``; and the root's ground-plane velocity is
inertialized too (``ground_velocity``: the dv W h_v term moves no position at the window's
end, but the clip enters the target at the target's speed instead of the simulation's), the
goal velocity being the target clip's own over its first frame (``seam``). The
soft contacts let landings sink, so the result is lifted (``ground.lift_above_ground``).
"""

from __future__ import annotations

import numpy as np

from pipeline.clipend.arrival import arrive, run_in
from pipeline.clips.clip import Clip
from pipeline.clipend.frames import sim_frames
from pipeline.clipend.ground import lift_above_ground
from pipeline.clipend.inertialize import inertialize
from pipeline.clipend.leg_ik import solver_for
from pipeline.clipend.placement import planted_end
from pipeline.clipend.seam import target_velocity


def planted_end_frames(problem, sim: Clip, times: np.ndarray, goal: np.ndarray, *,
                       place: bool = True, arrival: float = 0.0,
                       windup: float | None = None) -> np.ndarray:
    """The ``planted`` end's frames (F, 7 + J) at ``times`` (F,) s for the simulated motion
    ``sim`` ending on ``goal`` (7 + J,), placed on the planted foot unless ``place`` is False
    (the "goal" anchor keeps the literal goal placement); with ``arrival`` > 0 its last
    ``arrival`` s join the target clip's run-in (``arrival``; the cut search asks for it only
    into a target that moves, ``arrival.target_moves``); ``windup``: the most the velocity
    term may swing a joint back (rad; None: no bound; ``inertialize``)."""
    solver, window = solver_for(problem.rig.name), None
    if place:
        goal, window = planted_end(solver, sim_frames(solver.model, sim, times)[0], times, goal)
    dt = float(times[1] - times[0]) if len(times) > 1 else 1.0 / 30.0
    out = inertialize(problem.rig.name, sim, times, goal,
                      target_velocity(problem, solver.model, dt),
                      ground_velocity=True, hold_feet=True, window=window, windup=windup)
    if arrival > 0:
        out = arrive(solver.model, out, times, run_in(problem, times, out[-1]), span=arrival)
    return lift_above_ground(solver, out)
