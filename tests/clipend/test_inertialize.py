"""The inertialized end: leg IK, the offset's decay, the feet's steps and the clip it makes."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pipeline.clips import Clip, load_clip
from pipeline.clipend import window
from pipeline.clipend.clip import end_pose, transition_clip
from pipeline.clipend.contact import CONTACT_HEIGHT
from pipeline.clipend.curves import hermite5
from pipeline.clipend.feet import STEP_MIN
from pipeline.clipend.frames import simulated_frames
from pipeline.clipend.inertialize import inertialize
from pipeline.clipend.leg_ik import MAX_REACH, knee_angle, solver_for
from pipeline.clipend.linear import linear_end

RIG = "humanoid30"


def test_knee_angle_by_hand():
    # l1 = l2 = 0.4 m, hip-ankle 0.4 sqrt(2): a right angle inside, 90 degrees of flex
    assert knee_angle(0.4 * np.sqrt(2), 0.4, 0.4, 0.0, 3.0) == pytest.approx(np.pi / 2)
    # beyond reach: clamped to MAX_REACH of the straight leg, never straight, never stretched
    bent = knee_angle(5.0, 0.4, 0.4, 0.0, 3.0)
    d = np.sqrt(2 * 0.16 + 2 * 0.16 * np.cos(bent))
    assert bent > 0.05 and d == pytest.approx(MAX_REACH * 0.8)
    assert knee_angle(0.4 * np.sqrt(2), 0.4, 0.4, 0.0, 1.0) == 1.0  # the joint limit wins


def _within_limits(solver, q):
    m = solver.model
    for leg in solver.legs:
        lo_hi = [(leg.hip_q, leg.hip_range), ([leg.knee_q], leg.knee_range[None]),
                 ([leg.ankle_q], leg.ankle_range[None])]
        for adr, rng in lo_hi:
            v = q[np.asarray(adr)]
            assert np.all(v >= rng[:, 0] - 1e-12) and np.all(v <= rng[:, 1] + 1e-12)
    assert m is not None


@pytest.mark.parametrize("move", [(0.05, 0.0, -0.10, 0.0), (-0.04, 0.03, -0.20, 0.15),
                                  (0.0, -0.05, -0.30, -0.2)])
def test_planted_foot_stays_within_a_millimetre_while_the_hips_move(solver, stand, move):
    dx, dy, dz, yaw = move
    planted = [solver.foot_frame(stand, leg)[0] for leg in solver.legs]
    q = stand.copy()
    q[:3] += (dx, dy, dz)
    turn = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    mujoco.mju_mulQuat(q[3:7], turn, stand[3:7].copy())
    for leg, target in zip(solver.legs, planted):
        q = solver.solve(q, leg, target)
    for leg, target in zip(solver.legs, planted):
        assert np.linalg.norm(solver.foot_frame(q, leg)[0] - target) < 1e-3
    _within_limits(solver, q)


def test_ik_never_extrapolates_a_straight_leg(solver, stand):
    leg = solver.legs[0]
    solver.pose(stand)
    hip = solver.data.xanchor[leg.hip_jnt[0]].copy()
    target = hip + np.array([0.0, 0.0, -3.0])  # three metres below the hip: out of reach
    own = np.linalg.norm(solver.foot_frame(stand, leg)[0] - hip)  # the pose's own leg
    q = solver.solve(stand, leg, target)
    ankle = solver.foot_frame(q, leg)[0]
    # never longer than MAX_REACH of the straight leg, or than the pose's own leg if that was
    # straighter already; the segments keep their lengths (a rigid chain)
    assert np.linalg.norm(ankle - hip) <= max(MAX_REACH * (leg.l1 + leg.l2), own) + 1e-9
    assert np.linalg.norm(ankle - hip) < leg.l1 + leg.l2
    assert q[leg.knee_q] >= min(stand[leg.knee_q], 0.05) - 1e-12  # bent as it was, or more
    _within_limits(solver, q)


def test_hermite_bases():
    h = 1e-6
    for u, p, dp, v, dv in ((0.0, 0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 0.0, 0.0, 1.0)):
        hp, hv = hermite5(np.array([u]))
        assert hp[0] == pytest.approx(p) and hv[0] == pytest.approx(v, abs=1e-12)
        a, b = (u - h, u) if u == 1.0 else (u, u + h)
        slope_p = (hermite5(np.array([b]))[0] - hermite5(np.array([a]))[0]) / h
        slope_v = (hermite5(np.array([b]))[1] - hermite5(np.array([a]))[1]) / h
        assert slope_p[0] == pytest.approx(dp, abs=1e-5)
        assert slope_v[0] == pytest.approx(dv, abs=1e-5)


def test_window_follows_the_offset():
    assert window.window_length(0.0, 1.0) == 0.0
    assert window.window_length(0.01, 1.0) == window.MIN_WINDOW
    assert window.window_length(0.2, 2.0) == pytest.approx(1.875 * 0.2 / window.PEAK_SPEED)
    assert window.window_length(5.0, 2.0) == window.MAX_WINDOW
    assert window.window_length(5.0, 0.3) == 0.3


def _made_clip(stand, fps=240.0, duration=0.8, lift=0.5):
    """A hand-made simulated motion in the air (no foot near the ground): the arms and spine
    swing at constant speed, the root rises; returned with its times at ``fps``."""
    n = int(round(duration * fps)) + 1
    t = np.arange(n) / fps
    q = np.tile(stand, (n, 1))
    q[:, 2] += lift + 0.1 * t
    q[:, 7:13] += 0.3 * t[:, None]  # spine and head hinges
    return Clip("made", RIG, fps, q), t


def test_zero_offset_changes_nothing(stand):
    sim, t = _made_clip(stand)
    times, frames = simulated_frames(sim, 240.0)
    v = np.zeros(sim.qpos.shape[1] - 1)
    mujoco.mj_differentiatePos(solver_for(RIG).model, v, 1 / 240.0, sim.qpos[-2], sim.qpos[-1])
    out = inertialize(RIG, sim, times, sim.qpos[-1], v)
    np.testing.assert_array_equal(out, frames)


def test_position_and_velocity_continuous_at_both_ends_of_the_window(stand):
    sim, t = _made_clip(stand)
    fps = 240.0
    times, frames = simulated_frames(sim, fps)
    goal = sim.qpos[-1].copy()
    goal[7:13] -= 0.15  # the goal pose differs: an offset to decay
    goal[2] -= 0.05
    v_goal = np.zeros(len(goal) - 1)
    v_goal[6:12] = -0.2  # and arrives with another velocity
    out = inertialize(RIG, sim, times, goal, v_goal)
    np.testing.assert_array_equal(out[-1], goal)
    W = window.window_length(window.bone_offset(solver_for(RIG), frames[-1], goal), times[-1])
    k0 = int(np.searchsorted(times, times[-1] - W))
    assert 5 < k0 < len(times) - 5
    np.testing.assert_array_equal(out[:k0], frames[:k0])  # untouched before the window
    vel = np.diff(out, axis=0) * fps
    sim_vel = np.diff(frames, axis=0) * fps
    # entering the window: position and velocity as the simulation's (c, c', c'' = 0)
    assert np.abs(out[k0] - frames[k0]).max() < 1e-4
    assert np.abs(vel[k0 - 1] - sim_vel[k0 - 1]).max() < 1e-2  # the interval into the window
    # leaving it: on the goal pose, with the goal's velocity in the corrected joints
    assert np.abs(vel[-1, 7:13] - v_goal[6:12]).max() < 1e-2
    # and no kink anywhere: velocity changes per frame stay small
    assert np.abs(np.diff(vel[:, 7:13], axis=0)).max() < 0.05


def test_the_windup_bound_keeps_the_velocity_terms_back_swing_under_it(stand):
    """Arriving with a fast joint velocity over a long window, the velocity term first swings
    the joint back by 16/81 |dv| W; with ``windup`` no joint swings back past the bound, and
    the clip still ends on the goal pose with the goal's velocity."""
    from pipeline.clipend.inertialize import WINDUP_SHARE, velocity_windows

    sim, t = _made_clip(stand)
    fps = 240.0
    times, frames = simulated_frames(sim, fps)
    goal = sim.qpos[-1].copy()
    v_sim = np.zeros(len(goal) - 1)
    mujoco.mj_differentiatePos(solver_for(RIG).model, v_sim, 1 / 240.0, sim.qpos[-2],
                               sim.qpos[-1])
    v_goal = v_sim.copy()
    v_goal[6] += 8.0  # a spine hinge arriving at 8 rad/s more than the simulation's
    W = float(times[-1])  # the whole clip, 0.8 s
    swing = {}
    for bound in (None, 0.1):
        out = inertialize(RIG, sim, times, goal, v_goal, window=W, windup=bound)
        np.testing.assert_array_equal(out[-1], goal)
        vel = (out[-1, 7] - out[-2, 7]) * fps
        assert vel == pytest.approx(v_goal[6], abs=0.5)  # arrives at the goal's velocity
        swing[bound] = float(-(out[:, 7] - frames[:, 7]).min())  # the back swing, rad
    assert swing[None] == pytest.approx(WINDUP_SHARE * 8.0 * W, rel=0.05)
    assert swing[0.1] <= 0.1 + 1e-3 < swing[None]
    w = velocity_windows(np.array([8.0, 0.01, 0.0]), W, 0.1)
    assert w[0] == pytest.approx(0.1 / (WINDUP_SHARE * 8.0)) and w[1] == w[2] == W


def _inertialized(problem):
    """The stand -> crouch guess's clip with the ``inertialize`` end, and the simulated motion
    at its frames (times (F,), frames (F, 7 + J)) it starts from."""
    x = problem.initial_guess()
    clip = transition_clip(problem, x, fps=30, end="inertialize")
    rollout = problem.simulate(x[None])[0]
    res = problem.score(rollout)
    sim = Clip("s", RIG, 1 / problem.frame_dt, rollout.qpos[: res.i_max + 1])
    return x, clip, rollout.qpos[res.i_max], simulated_frames(sim, 30)


def test_inertialized_clip_runs_from_the_start_state_to_the_goal_pose_above_the_ground(
        stand_crouch):
    _, clip, cut_q, (times, frames) = _inertialized(stand_crouch)
    np.testing.assert_array_equal(clip.qpos[-1], end_pose(stand_crouch, cut_q))
    assert clip.notes["end"] == "inertialize"
    np.testing.assert_allclose(clip.qpos[0], frames[0], atol=1e-9)  # starts on the start state
    solver = solver_for(RIG)
    assert min(solver.lowest_point(q) for q in clip.qpos) > -0.005  # no body below ground


def test_inertialized_end_steps_a_grounded_foot_that_moves_further_than_a_slide(stand_crouch):
    # the achieved anchor puts the crouch's feet 8-11 cm from the simulated ones: more than
    # STEP_MIN, so each foot, grounded all along in the simulation, is lifted and set down
    # on the goal pose's foot instead of sliding there
    _, clip, _, (times, frames) = _inertialized(stand_crouch)
    solver = solver_for(RIG)
    for leg in solver.legs:
        sim_low = [solver.lowest_foot_point(leg, *solver.foot_frame(q, leg)) for q in frames]
        low = [solver.lowest_foot_point(leg, *solver.foot_frame(q, leg)) for q in clip.qpos]
        moved = np.linalg.norm(solver.foot_frame(clip.qpos[-1], leg)[0][:2]
                               - solver.foot_frame(frames[-1], leg)[0][:2])
        assert moved > STEP_MIN and max(sim_low) <= CONTACT_HEIGHT
        assert max(low) > CONTACT_HEIGHT  # lifted off the ground: a step, not a slide
        assert abs(low[-1] - low[0]) < CONTACT_HEIGHT  # and set down again


def test_linear_end_is_the_thesis_blend_and_an_unknown_end_is_refused(stand_crouch):
    x, _, cut_q, (times, frames) = _inertialized(stand_crouch)
    goal = end_pose(stand_crouch, cut_q)
    linear = transition_clip(stand_crouch, x, fps=30, end="linear")
    np.testing.assert_allclose(linear.qpos, linear_end(frames, times, goal), atol=1e-12)
    with pytest.raises(ValueError, match="end must be one of"):
        transition_clip(stand_crouch, x, fps=30, end="cubic")
