"""Where each foot goes in the end window: held, slid or stepped to the goal pose's foot.

A foot stays where the simulation put it until the goal pose needs it elsewhere: it follows
the simulated foot (one within ``CONTACT_HEIGHT`` of the ground stays on it, rolling to the
goal's foot angle on its sole) plus the move the goal pose needs. A small move (<=
``STEP_MIN`` on the ground plane) is spread over the whole window; a larger one is a step (the
feet one after the other, the higher one first, each at most ``STEP_TIME``), the foot lifted
by max(``LIFT``, ``LIFT_PER_M`` x the step) before it moves (``STEP_DELAY``). With ``hold``, a
foot planted when the window starts does not follow the simulated foot (whose rolling, mixed
with the goal's foot angle, slides it): it stays where it is, turning to the goal's heading
about its front inner sole corner (``contact.pivot_corner``), its lowest point following the
simulated foot's height (a straight leg would bend by degrees for a millimetre), that height
correction fading out as the foot arrives. Two-bone leg IK (``leg_ik``) puts the ankle there.
Times in s, positions in m.
"""

from __future__ import annotations

import numpy as np

from pipeline.clipend.contact import CONTACT_HEIGHT, pivot_corner
from pipeline.clipend.curves import heading_change, hermite5, turned, yaw_turn
from pipeline.clipend.leg_ik import LegSolver

STEP_MIN = 0.03  # m: ground-plane moves of a planted foot up to this slide, longer ones step
STEP_TIME = 0.5  # s: longest step
LIFT = 0.05  # m: least peak lift of a foot in a step
STEP_DELAY = 0.05  # fraction of a step spent lifting before the foot moves (and setting down)
LIFT_PER_M = 0.3  # m of lift per m of step, where that is more
WARM_MISS = 0.01  # m: an IK miss past which the previous frame's leg is tried as the start


class FootPath:
    """Where a foot's ankle (3,) and forward axis (3,) are in frame k at time t (s): where the
    simulation had it, plus the move the goal pose needs, made in ``[start, start + span]``:
    a slow slide for a short move, a lifted step for a long one (module docstring)."""

    def __init__(self, solver: LegSolver, leg, sim: np.ndarray, goal_q: np.ndarray,
                 window: np.ndarray, *, hold: bool = False):
        self.solver, self.leg = solver, leg
        self.sim = {int(k): solver.foot_frame(sim[k], leg) for k in window}
        self.low = {k: solver.lowest_foot_point(leg, *f) for k, f in self.sim.items()}
        first = self.sim[int(window[0])]
        self.hold = hold and solver.lowest_foot_point(leg, *first) <= CONTACT_HEIGHT
        self.goal_p, goal_r = solver.foot_frame(goal_q, leg)
        self.goal_f = goal_r[:, 0]
        self.goal_low = solver.lowest_foot_point(leg, self.goal_p, goal_r)
        self.pivot, end_p = None, self.sim[int(window[-1])][0]
        if self.hold:
            # planted when the window starts: it stays there (the simulation's own rolling
            # and shuffling inside the window is not followed), turning about its pivot
            # corner to the goal's heading, until it moves to the goal's place
            self.sim = {k: first for k in self.sim}
            self.pivot = pivot_corner(solver, leg, *first, sim[int(window[0]), :2])
            end_p = self._pivoted(*first, self.goal_f)
        self.distance = float(np.linalg.norm(self.goal_p[:2] - end_p[:2]))
        self.end_p = end_p
        self.stepping = self.distance > STEP_MIN
        self.height = float(end_p[2])
        self.start, self.span = 0.0, 1.0
        self.grounded = False

    def at(self, k: int, t: float) -> tuple[np.ndarray, np.ndarray]:
        u = float(np.clip((t - self.start) / self.span, 0.0, 1.0))
        # a step lifts the foot before it moves it and sets it down after
        a = STEP_DELAY if self.stepping else 0.0
        s = float(hermite5((u - a) / (1.0 - 2.0 * a))[0])
        p0, r0 = self.sim[k]
        f = r0[:, 0] + s * (self.goal_f - r0[:, 0])
        f /= np.linalg.norm(f)
        if self.hold:
            p = self._pivoted(p0, r0, f) + s * (self.goal_p - self.end_p)
        else:
            p = p0 + s * (self.goal_p - p0)
        # a foot on the ground stays on it (rolling to the goal's foot angle about its sole),
        # one in the air never goes lower than the ground or the goal's foot
        sim_low = self.low[k]  # the simulated foot's own, held or not
        rot = turned(r0, f)
        low = self.solver.lowest_foot_point(self.leg, p, rot)
        self.grounded = sim_low <= CONTACT_HEIGHT
        if self.grounded:
            goal_low = sim_low + s * (self.goal_low - sim_low)
            p[2] += (1.0 - s) * (goal_low - low) if self.hold else goal_low - low
        else:
            p[2] += max(0.0, min(0.0, self.goal_low) - low)
        if self.stepping:
            p[2] += max(LIFT, LIFT_PER_M * self.distance) * np.sin(np.pi * u) ** 2
        return p, f

    def _pivoted(self, p0: np.ndarray, r0: np.ndarray, f: np.ndarray) -> np.ndarray:
        """The ankle (3,) of the foot (p0, r0) turned about its pivot corner to heading f."""
        pivot = p0 + r0 @ self.pivot
        return pivot + yaw_turn(p0 - pivot, heading_change(r0[:, 0], f))


def schedule_steps(paths: list[FootPath], T: float, W: float) -> None:
    """Short moves spread over the whole window; steps one foot after the other at its end
    (the foot that is higher at the cut first), each ``STEP_TIME`` long at most."""
    steppers = sorted((p for p in paths if p.stepping), key=lambda p: -p.height)
    for p in paths:
        p.start, p.span = T - W, W
    if not steppers:
        return
    span = min(STEP_TIME, W / len(steppers))
    for i, p in enumerate(steppers):
        p.start, p.span = T - (len(steppers) - i) * span, span


def solve_legs(solver: LegSolver, paths, q: np.ndarray, goals,
               warm: np.ndarray | None = None) -> np.ndarray:
    """Pose ``q`` (7 + J,) with every leg moved onto its (ankle target, forward) in ``goals``.

    warm: the previous frame's solved pose (7 + J,): where the IK from ``q``'s own leg misses
    its ankle target by more than ``WARM_MISS``, it is solved again from that frame's leg and
    the nearer of the two kept. The end window's joint-space correction can swing a leg far
    from where its foot must be (into RobotExpressive's Running the right foot 0.5 m above
    its target), and the local IK from there stops on another branch for a frame or three:
    the previous frame's leg is a start on the path the foot is on."""
    for path, (target, forward) in zip(paths, goals):
        solved = solver.solve(q, path.leg, target, forward)
        miss = _miss(solver, solved, path.leg, target)
        if warm is not None and miss > WARM_MISS:
            start = q.copy()
            legs = [*path.leg.hip_q, path.leg.knee_q, path.leg.ankle_q]
            start[legs] = warm[legs]
            again = solver.solve(start, path.leg, target, forward)
            if _miss(solver, again, path.leg, target) < miss:
                solved = again
        q = solved
    return q


def _miss(solver: LegSolver, q: np.ndarray, leg, target: np.ndarray) -> float:
    """How far (m) pose q's ankle of ``leg`` is from ``target``."""
    return float(np.linalg.norm(target - solver.foot_frame(q, leg)[0]))


def shortfall(solver: LegSolver, paths, q: np.ndarray, goals) -> float:
    """How far (m) the farthest grounded foot of pose q is from its target."""
    short = 0.0
    for path, (target, _) in zip(paths, goals):
        if path.grounded:
            short = max(short, float(np.linalg.norm(target - solver.foot_frame(q, path.leg)[0])))
    return short
