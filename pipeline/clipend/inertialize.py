"""The inertialized end: the remaining offset decays with continuous velocity, and feet that
are on the ground stay there (``docs/export.md``, "The end").

1. offset: ``d`` = the goal pose minus the simulated end pose (MuJoCo tangent vector, (6 + J,):
   root translation, root rotation vector, hinge angles), and ``dv`` = the goal state's
   velocity minus the simulation's at the cut. The root's ground-plane translation gets no
   velocity term unless ``ground_velocity``: it comes from the simulation (with the "achieved"
   anchor its offset is 0 too, so the whole body is never slid onto the goal).
2. correction: c(t) = d h_p(u) + dv W h_v(u), u = (t - (T - W)) / W on the window [T - W, T];
   quintic Hermite bases (``curves.hermite5``) with c, c', c'' = 0 at the window's start (the
   clip leaves the simulation without a kink) and c = d, c' = dv, c'' = 0 at its end (the clip
   arrives on the goal pose with the goal's velocity, so it runs on into the target clip). A
   zero offset changes nothing. The velocity term moves no position at the window's end, so
   before it arrives with dv it swings the other way, by ``WINDUP_SHARE`` |dv| W at u = 2/3:
   into a run (hips at 10 rad/s, W 0.8 s) that is 1.6 rad, the leg thrown back and up before
   it is swung through. With ``windup`` each degree of freedom's velocity term runs over the
   window's last W_v = min(W, windup / (``WINDUP_SHARE`` |dv|)) s instead, so it swings back
   at most ``windup`` (rad; m for the root's translation).
3. window length W follows the offset's size (``window.window_length``).
4. feet: each foot held, slid or stepped to the goal pose's foot (``feet``), the ankle put
   there by two-bone leg IK (``leg_ik``).
5. ground: a frame whose body dips below its floor (``ground.floors``) is raised, one whose
   grounded foot is out of reach is lowered to it, by at most ``MAX_LOWER`` (a foot the legs
   cannot reach from there stays short: into RobotExpressive's Running, whose long stride
   the feet's straight world-space paths cannot follow, the unbounded guard dropped the hips
   by 0.4 m mid-clip and snapped them back); those height changes are smoothed over
   +-``GUARD_SMOOTHING`` frames (a raise never made smaller) and the legs solved again. With
   ``hold_feet`` the legs' IK and the guard's height change are faded in over the window's
   first ``RAMP_TIME`` (the IK's solution for the simulated feet is not the simulated leg, so
   the first frame would jump), and what is then below the floor is raised once more
   (``ground.raise_window``). The smoothed height change fades out over the last
   ``GUARD_SMOOTHING`` + 1 frames, into the goal pose's own height at the last frame.

The last frame is the goal pose exactly. Times in s, positions in m, angles in rad.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pipeline.clipend.curves import envelope, hermite5
from pipeline.clipend.feet import FootPath, schedule_steps, shortfall, solve_legs
from pipeline.clipend.frames import sim_frames
from pipeline.clipend.ground import GUARD_SMOOTHING, below, floors, raise_window
from pipeline.clipend.leg_ik import LegSolver, solver_for
from pipeline.clipend.window import bone_offset, pose_difference, window_length

GROUND_PASSES = 3
WINDUP_SHARE = 16.0 / 81.0  # -min h_v (at u = 2/3): the velocity term's back swing per |dv| W
MAX_LOWER = 0.05  # m: the most the guard lowers the hips to reach a foot
RAMP_TIME = 0.15  # s: the held feet's IK fades in over this much of the window's start


def inertialize(rig_name: str, sim, times: np.ndarray, goal: np.ndarray,
                v_goal: np.ndarray, *, ground_velocity: bool = False, hold_feet: bool = False,
                window: float | None = None, windup: float | None = None) -> np.ndarray:
    """The clip's frames (F, 7 + J) at ``times`` (F,) s with the inertialized end.

    sim: the simulated motion up to the cut (a ``Clip``, any frame rate); goal (7 + J,): the
    clip's last frame; v_goal (6 + J,): the goal state's MuJoCo velocity. ground_velocity:
    also bring the root's ground-plane velocity to the goal's (else it stays the simulation's).
    hold_feet: a foot planted when the window starts stays there until it moves to the goal's
    (else it follows the simulated foot). window: the window's length (s; None: from the
    offset, ``window_length``). windup: the most the velocity term may swing a degree of
    freedom back (rad, m; None: it runs over the whole window; module docstring, 2.).
    """
    solver = solver_for(rig_name)
    m = solver.model
    frames, v_end = sim_frames(m, sim, times)
    out = frames.copy()
    if len(out) < 2:
        return np.array([goal], dtype=float)
    d = pose_difference(m, out[-1], goal)
    dv = np.asarray(v_goal, float) - v_end
    if not ground_velocity:
        dv[:2] = 0.0  # the root's ground-plane motion is the simulation's
    size = bone_offset(solver, out[-1], goal)
    if max(size, np.abs(d).max(), np.abs(dv).max()) < 1e-12:
        out[-1] = goal
        return out
    T = float(times[-1])
    W = window_length(max(size, 1e-3), T) if window is None else min(float(window), T)
    times = np.asarray(times, float)
    u = (times - (T - W)) / W
    h_p = hermite5(u)[0]
    w_v = velocity_windows(dv, W, windup)
    for k in np.flatnonzero(u > 0):
        h_v = hermite5((times[k] - (T - w_v)) / w_v)[1]
        mujoco.mj_integratePos(m, out[k], d * h_p[k] + dv * w_v * h_v, 1.0)
    plant_feet(solver, frames, out, times, np.flatnonzero(u > 0), T, W, hold=hold_feet,
               ramp=hold_feet)
    out[-1] = goal
    return out


def velocity_windows(dv: np.ndarray, W: float, windup: float | None) -> np.ndarray:
    """(6 + J,) each degree of freedom's velocity-term window (s): W, shortened where the
    back swing ``WINDUP_SHARE`` |dv| W would pass ``windup`` (module docstring, 2.)."""
    w = np.full(len(dv), float(W))
    if windup is not None:
        swing = WINDUP_SHARE * np.abs(np.asarray(dv, float))
        w = np.where(swing * W > windup, windup / np.maximum(swing, 1e-12), w)
    return np.maximum(w, 1e-6)


def plant_feet(solver: LegSolver, sim: np.ndarray, out: np.ndarray, times: np.ndarray,
               window: np.ndarray, T: float, W: float, *, hold: bool = False,
               ramp: bool = False) -> None:
    """Leg IK and the ground guard on the window's frames (not the last), in place.

    The guard's height changes are found frame by frame, then smoothed (a raise is never made
    smaller, a lowering never shallower) and the legs solved once more on the smoothed heights,
    so the guard does not add jerk of its own."""
    frames = window[:-1]
    if len(frames) < 1:
        return
    paths = [FootPath(solver, leg, sim, out[-1], window, hold=hold) for leg in solver.legs]
    schedule_steps(paths, T, W)
    goals = {int(k): [path.at(int(k), float(times[k])) for path in paths] for k in frames}
    base = out.copy()
    floor = floors(solver, sim)
    dz = np.zeros(len(out))
    for k in frames:
        for _ in range(GROUND_PASSES + 1):
            out[k] = solve_legs(solver, paths, out[k], goals[int(k)], warm=out[k - 1])
            dip = below(solver, out[k], floor[k])
            short = shortfall(solver, paths, out[k], goals[int(k)])
            if dip > 1e-6:  # never below the ground: raise the body
                step = dip
            elif short > 1e-4 and dz[k] > -MAX_LOWER:  # a grounded foot out of reach:
                step = -min(short, MAX_LOWER + dz[k])  # lower the hips to it, so far
            else:
                break
            out[k, 2] += step
            dz[k] += step
    if np.any(dz):
        smooth = envelope(dz, GUARD_SMOOTHING)
        # and faded out into the last frame, which is the goal pose as it is: a lowering
        # carried up to the frame before it snaps there (crouch -> stand: 4 mm of hips, 10
        # degrees of a near-straight knee in one frame)
        m = GUARD_SMOOTHING + 1
        smooth *= 1.0 - hermite5((np.arange(len(out)) - (len(out) - 1 - m)) / m)[0]
        for k in frames:
            q = base[k].copy()
            q[2] += smooth[k]
            out[k] = solve_legs(solver, paths, q, goals[int(k)], warm=out[k - 1])
    if ramp:
        ramp_in(solver, base, out, times, frames, T - W, min(RAMP_TIME, W))
        raise_window(solver, floor, out, frames)


def ramp_in(solver: LegSolver, base: np.ndarray, out: np.ndarray, times: np.ndarray,
            frames: np.ndarray, start: float, span: float) -> None:
    """Fade the legs' IK and the guard's height change in over ``span`` s from the window's
    ``start``, in place: the IK's solution for the simulated feet is not the simulation's own
    leg (another hip swing, foot roll), so without it the window's first frame jumps."""
    idx = [2] + [int(a) for leg in solver.legs
                 for a in (*leg.hip_q, leg.knee_q, leg.ankle_q)]
    w = hermite5((np.asarray(times, float) - start) / span)[0]
    for k in frames:
        out[k, idx] = base[k, idx] + w[k] * (out[k, idx] - base[k, idx])
