"""The end of the exported clip: how the simulated motion reaches the goal pose (issue 12).

The simulation stops near, not on, the goal pose; the clip must end exactly on it. Three
treatments of the last part of the clip (``END_TREATMENTS``):

- ``"linear"``: the thesis's (8.3, DESIGN §7): the last ``BLEND_TIME`` = 0.2 s blended
  linearly, in joint space, onto the goal pose (``clip.linear_end``). It keeps the
  position continuous but not the velocity, and a body that fell 17 cm short is dragged there
  in 0.2 s, feet and all.
- ``"planted"`` (default): ``"inertialize"`` below, with these changes (made by
  ``clip.clip_of_rollout`` through ``placement.planted_end`` and the keyword options):
  the goal pose is placed where its anchor foot stands exactly on the simulation's planted
  foot when the window starts (``pipeline.clipend.placement``: no step for that foot, the
  root's ground offset a weight shift); the window is given (``window``), sized from the
  offset to that placement; feet planted when the window starts are held there
  (``hold_feet``, step 4); the IK and the guard fade in over ``RAMP_TIME`` (step 5); and the
  root's ground-plane velocity is inertialized too (``ground_velocity``: the dv W h_v term
  moves no position at the window's end, but the clip enters the target at the target's speed
  instead of the simulation's).
- ``"inertialize"`` (DESIGN §14): the remaining offset decays with continuous velocity,
  and feet that are on the ground stay there:

  1. offset: ``d`` = the goal pose minus the simulated end pose (MuJoCo tangent vector,
     (6 + J,): root translation, root rotation vector, hinge angles), and ``dv`` = the goal
     state's velocity minus the simulation's at the cut. The root's ground-plane translation
     gets no velocity term unless ``ground_velocity``: it comes from the simulation (with the
     "achieved" anchor its offset is 0 too, so the whole body is never slid onto the goal).
  2. correction: c(t) = d h_p(u) + dv W h_v(u), u = (t - (T - W)) / W on the window [T - W, T];
     quintic Hermite bases with c, c', c'' = 0 at the window's start (the clip leaves the
     simulation without a kink) and c = d, c' = dv, c'' = 0 at its end (the clip arrives on the
     goal pose with the goal's velocity, so it runs on into the target clip). A zero offset
     changes nothing.
  3. window length W follows the offset's size: the quintic's peak speed is 1.875 |d| / W, so
     W = 1.875 * (largest bone displacement, m) / ``PEAK_SPEED``, within [MIN_WINDOW,
     MAX_WINDOW] and never longer than the clip.
  4. feet: a foot stays where the simulation put it until the goal pose needs it elsewhere:
     it follows the simulated foot (one within ``CONTACT_HEIGHT`` of the ground stays on it,
     rolling to the goal's foot angle on its sole) plus the move the goal pose needs. A small
     move (<= ``STEP_MIN`` on the ground plane) is spread over the whole window; a larger one
     is a step (the feet one after the other, the higher one first, each at most
     ``STEP_TIME``), the foot lifted by max(``LIFT``, ``LIFT_PER_M`` x the step) before it
     moves (``STEP_DELAY``). Two-bone leg IK (``leg_ik``) puts the ankle there. With
     ``hold_feet``, a foot planted when the window starts does not follow the simulated foot
     (whose rolling, mixed with the goal's foot angle, slides it): it stays where it is,
     turning to the goal's heading about its front inner sole corner
     (``placement.pivot_corner``), its lowest point following the simulated foot's height (a
     straight leg would bend by degrees for a millimetre), that height correction fading out
     as the foot arrives.
  5. ground: a frame whose body dips below the ground (below the simulated frame's own lowest
     point, if that was already below) is raised, one whose grounded foot is out of reach is
     lowered to it; those height changes are smoothed over +-``GUARD_SMOOTHING`` frames (a
     raise never made smaller) and the legs solved again. With ``hold_feet`` the legs' IK and
     the guard's height change are faded in over the window's first ``RAMP_TIME`` (the IK's
     solution for the simulated feet is not the simulated leg, so the first frame would jump).

The last frame is the goal pose exactly. The ``planted`` end then lifts the whole clip above
the ground (``pipeline.clipend.ground``). Times in s, positions in m, angles in rad.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pipeline.clipend.leg_ik import LegSolver, solver_for
from pipeline.clipend.placement import heading_change, pivot_corner, yaw_turn

END_TREATMENTS = ("inertialize", "planted", "linear")
DEFAULT_END = "planted"
PEAK_SPEED = 0.6  # m/s: the correction's peak bone speed that sets the window length
MIN_WINDOW = 0.2  # s
MAX_WINDOW = 1.0  # s
CONTACT_HEIGHT = 0.02  # m: a foot this close to the ground is planted (as reports.metrics)
STEP_MIN = 0.03  # m: ground-plane moves of a planted foot up to this slide, longer ones step
STEP_TIME = 0.5  # s: longest step
LIFT = 0.05  # m: least peak lift of a foot in a step
STEP_DELAY = 0.05  # fraction of a step spent lifting before the foot moves (and setting down)
LIFT_PER_M = 0.3  # m of lift per m of step, where that is more
GROUND_PASSES = 3
GUARD_SMOOTHING = 3  # frames either side over which the guard's height changes are smoothed
RAMP_TIME = 0.15  # s: the held feet's IK fades in over this much of the window's start


def check_end(end: str) -> str:
    """``end`` if it names a treatment, else ValueError listing them."""
    if end not in END_TREATMENTS:
        raise ValueError(f"end must be one of {', '.join(END_TREATMENTS)}, got {end!r}")
    return end


def hermite5(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quintic bases on u in [0, 1] (clipped): h_p goes 0 -> 1 with zero slope and curvature
    at both ends; h_v is 0 at both ends with slope 0 -> 1 and zero curvature at both ends."""
    u = np.clip(np.asarray(u, float), 0.0, 1.0)
    return u ** 3 * (10 - 15 * u + 6 * u * u), u ** 3 * (-4 + 7 * u - 3 * u * u)


def window_length(offset_m: float, duration: float) -> float:
    """End window (s) for a largest bone displacement ``offset_m`` (m), 0 for no offset."""
    if offset_m <= 0 or duration <= 0:
        return 0.0
    w = float(np.clip(1.875 * offset_m / PEAK_SPEED, MIN_WINDOW, MAX_WINDOW))
    return min(w, duration)


def inertialize(rig_name: str, sim, times: np.ndarray, goal: np.ndarray,
                v_goal: np.ndarray, *, ground_velocity: bool = False, hold_feet: bool = False,
                window: float | None = None) -> np.ndarray:
    """The clip's frames (F, 7 + J) at ``times`` (F,) s with the inertialized end.

    sim: the simulated motion up to the cut (a ``Clip``, any frame rate); goal (7 + J,): the
    clip's last frame; v_goal (6 + J,): the goal state's MuJoCo velocity. ground_velocity:
    also bring the root's ground-plane velocity to the goal's (else it stays the simulation's).
    hold_feet: a foot planted when the window starts stays there until it moves to the goal's
    (else it follows the simulated foot). window: the window's length (s; None: from the
    offset, ``window_length``).
    """
    solver = solver_for(rig_name)
    m = solver.model
    frames, v_end = sim_frames(m, sim, times)
    out = frames.copy()
    if len(out) < 2:
        return np.array([goal], dtype=float)
    d = _difference(m, out[-1], goal)
    dv = np.asarray(v_goal, float) - v_end
    if not ground_velocity:
        dv[:2] = 0.0  # the root's ground-plane motion is the simulation's
    size = _bone_offset(solver, out[-1], goal)
    if max(size, np.abs(d).max(), np.abs(dv).max()) < 1e-12:
        out[-1] = goal
        return out
    T = float(times[-1])
    W = window_length(max(size, 1e-3), T) if window is None else min(float(window), T)
    u = (np.asarray(times, float) - (T - W)) / W
    h_p, h_v = hermite5(u)
    for k in np.flatnonzero(u > 0):
        mujoco.mj_integratePos(m, out[k], d * h_p[k] + dv * W * h_v[k], 1.0)
    _plant_feet(solver, frames, out, times, np.flatnonzero(u > 0), T, W, hold=hold_feet,
                ramp=hold_feet)
    out[-1] = goal
    return out


def sim_frames(m, sim, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The simulated motion at ``times`` (F, 7 + J) and its velocity at the cut (6 + J,).

    Past the cut (the clip is rounded up to a whole frame) the motion goes on at the cut's
    velocity, so rounding never stops the body for a frame."""
    v_end = np.zeros(m.nv)
    if sim.n_frames >= 2:
        mujoco.mj_differentiatePos(m, v_end, 1.0 / sim.fps, sim.qpos[-2], sim.qpos[-1])
    frames = []
    for t in np.asarray(times, float):
        q = sim.sample(min(t, sim.duration)).astype(float)
        if t > sim.duration:
            mujoco.mj_integratePos(m, q, v_end, t - sim.duration)
        frames.append(q)
    return np.array(frames), v_end


def _difference(m, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """qb - qa as a MuJoCo tangent vector (6 + J,) at qa."""
    v = np.zeros(m.nv)
    mujoco.mj_differentiatePos(m, v, 1.0, np.asarray(qa, float), np.asarray(qb, float))
    return v


def _bone_offset(solver: LegSolver, qa: np.ndarray, qb: np.ndarray) -> float:
    """Largest bone displacement (m) between two poses."""
    solver.pose(qa)
    a = solver.data.xpos[solver.bones].copy()
    solver.pose(qb)
    return float(np.linalg.norm(solver.data.xpos[solver.bones] - a, axis=1).max())


def _plant_feet(solver: LegSolver, sim: np.ndarray, out: np.ndarray, times: np.ndarray,
                window: np.ndarray, T: float, W: float, *, hold: bool = False,
                ramp: bool = False) -> None:
    """Leg IK and the ground guard on the window's frames (not the last), in place.

    The guard's height changes are found frame by frame, then smoothed (a raise is never made
    smaller, a lowering never shallower) and the legs solved once more on the smoothed heights,
    so the guard does not add jerk of its own."""
    frames = window[:-1]
    if len(frames) < 1:
        return
    paths = [_FootPath(solver, leg, sim, out[-1], window, hold=hold) for leg in solver.legs]
    _schedule_steps(paths, T, W)
    goals = {int(k): [path.at(int(k), float(times[k])) for path in paths] for k in frames}
    base = out.copy()
    dz = np.zeros(len(out))
    for k in frames:
        floor = min(0.0, solver.lowest_point(sim[k]))
        for _ in range(GROUND_PASSES + 1):
            out[k] = _solve_legs(solver, paths, out[k], goals[int(k)])
            dip = floor - solver.lowest_point(out[k])
            short = _shortfall(solver, paths, out[k], goals[int(k)])
            if dip > 1e-6:  # never below the ground: raise the body
                step = dip
            elif short > 1e-4:  # a grounded foot out of reach: lower the hips to it
                step = -short
            else:
                break
            out[k, 2] += step
            dz[k] += step
    if np.any(dz):
        smooth = envelope(dz, GUARD_SMOOTHING)
        for k in frames:
            q = base[k].copy()
            q[2] += smooth[k]
            out[k] = _solve_legs(solver, paths, q, goals[int(k)])
    if ramp:
        _ramp_in(solver, base, out, times, frames, T - W, min(RAMP_TIME, W))
        _raise_above(solver, sim, out, frames)


def _raise_above(solver: LegSolver, sim: np.ndarray, out: np.ndarray,
                 frames: np.ndarray) -> None:
    """Raise, in place, any frame still below the ground (below the simulated frame's own
    lowest point, if that was lower) after the fade-in or the guard's lowering for a foot out
    of reach: the raises smoothed as the guard's (never made smaller)."""
    dz = np.zeros(len(out))
    for k in frames:
        dz[k] = max(0.0, min(0.0, solver.lowest_point(sim[k])) - solver.lowest_point(out[k]))
    if np.any(dz > 1e-6):
        out[:, 2] += envelope(dz, GUARD_SMOOTHING) * np.isin(np.arange(len(out)), frames)


def _ramp_in(solver: LegSolver, base: np.ndarray, out: np.ndarray, times: np.ndarray,
             frames: np.ndarray, start: float, span: float) -> None:
    """Fade the legs' IK and the guard's height change in over ``span`` s from the window's
    ``start``, in place: the IK's solution for the simulated feet is not the simulation's own
    leg (another hip swing, foot roll), so without it the window's first frame jumps."""
    idx = [2] + [int(a) for leg in solver.legs
                 for a in (*leg.hip_q, leg.knee_q, leg.ankle_q)]
    w = hermite5((np.asarray(times, float) - start) / span)[0]
    for k in frames:
        out[k, idx] = base[k, idx] + w[k] * (out[k, idx] - base[k, idx])


def _solve_legs(solver: LegSolver, paths, q: np.ndarray, goals) -> np.ndarray:
    for path, (target, forward) in zip(paths, goals):
        q = solver.solve(q, path.leg, target, forward)
    return q


def _shortfall(solver: LegSolver, paths, q: np.ndarray, goals) -> float:
    """How far (m) the farthest grounded foot of pose q is from its target."""
    short = 0.0
    for path, (target, _) in zip(paths, goals):
        if path.grounded:
            short = max(short, float(np.linalg.norm(target - solver.foot_frame(q, path.leg)[0])))
    return short


def envelope(dz: np.ndarray, half: int) -> np.ndarray:
    """``dz`` (F,) smoothed without shrinking it: the raises (> 0) through a moving maximum,
    the lowerings (< 0) through a moving minimum, each over +-``half`` frames, then a
    triangular filter of the same half-width (which stays within the moving extreme)."""
    n = len(dz)
    up, down = np.maximum(dz, 0.0), np.minimum(dz, 0.0)
    idx = [np.clip(np.arange(n) + d, 0, n - 1) for d in range(-half, half + 1)]
    up = np.max([up[i] for i in idx], axis=0)
    down = np.min([down[i] for i in idx], axis=0)
    w = np.array([half + 1 - abs(d) for d in range(-half, half + 1)], float)
    w /= w.sum()
    tri = (lambda a: np.sum([wi * a[i] for wi, i in zip(w, idx)], axis=0))
    return tri(up) + tri(down)


class _FootPath:
    """Where a foot's ankle (3,) and forward axis (3,) are in frame k at time t (s): where the
    simulation had it, plus the move the goal pose needs, made in ``[start, start + span]``:
    a slow slide for a short move, a lifted step for a long one (module docstring, step 4)."""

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
        rot = _turned(r0, f)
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


def _schedule_steps(paths: list[_FootPath], T: float, W: float) -> None:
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


def _turned(rot: np.ndarray, forward: np.ndarray) -> np.ndarray:
    """``rot`` (3, 3) turned by the smallest rotation that takes its x axis onto ``forward``."""
    x = rot[:, 0]
    axis = np.cross(x, forward)
    sin, cos = np.linalg.norm(axis), float(x @ forward)
    if sin < 1e-12:
        return rot
    k = axis / sin
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return (np.eye(3) + sin * K + (1 - cos) * K @ K) @ rot
