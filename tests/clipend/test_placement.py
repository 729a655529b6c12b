"""The "planted" end: the goal pose placed on the simulation's planted foot, and
the root's ground velocity inertialized into the target."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pipeline.clips import Clip, load_clip
from pipeline.clipend.clip import end_pose, transition_clip
from pipeline.clipend.contact import pivot_corner, planted_feet
from pipeline.clipend.frames import sim_frames, simulated_frames
from pipeline.clipend.inertialize import RAMP_TIME, inertialize
from pipeline.clipend.placement import anchor_foot, planted_end, planted_placement

RIG = "humanoid30"


def _feet(solver, q):
    return [solver.foot_frame(q, leg)[0] for leg in solver.legs]


def test_placement_puts_the_goal_feet_on_the_planted_feet(solver, crouch):
    # hand-made: the simulation ends on the goal pose itself, 0.23 m forward and 0.07 m left
    # of where the achieved anchor (its root) would put it: both feet planted
    sim_end = crouch.copy()
    sim_end[:2] += (0.23, 0.07)
    assert planted_feet(solver, sim_end) == [0, 1]
    goal = crouch.copy()
    goal[:2] = sim_end[:2] + (-0.11, 0.05)  # the achieved anchor's placement, mispositioned
    placed = planted_placement(solver, sim_end, goal)
    np.testing.assert_array_equal(placed[2:], goal[2:])  # the pose and heading untouched
    for a, b in zip(_feet(solver, placed), _feet(solver, sim_end)):
        assert np.linalg.norm(a - b) < 1e-3


def test_the_anchor_foot_is_kept_exactly_and_only_it(solver, crouch):
    # the simulated stance is wider than the goal's: the lowest planted foot is kept exactly
    sim_end = crouch.copy()
    left = solver.legs[0]
    forward = solver.foot_frame(crouch, left)[1][:, 0]
    sim_end = solver.solve(sim_end, left, _feet(solver, crouch)[0] + (0.0, 0.06, 0.01), forward)
    i = anchor_foot(solver, sim_end)
    assert i == 1  # the right foot is the lower one (the left was lifted 1 cm)
    placed = planted_placement(solver, sim_end, crouch)
    assert np.linalg.norm(_feet(solver, placed)[1] - _feet(solver, sim_end)[1]) < 1e-9
    assert np.linalg.norm(_feet(solver, placed)[0][:2] - _feet(solver, sim_end)[0][:2]) > 0.05
    # in the air: no planted foot, no move
    air = crouch.copy()
    air[2] += 0.3
    assert anchor_foot(solver, air) is None
    np.testing.assert_array_equal(planted_placement(solver, air, crouch), crouch)


def _moving_clip(stand, fps=240.0, duration=0.8):
    """A hand-made motion in the air whose root drifts forward at 0.2 m/s."""
    n = int(round(duration * fps)) + 1
    t = np.arange(n) / fps
    q = np.tile(stand, (n, 1))
    q[:, 2] += 0.5
    q[:, 0] += 0.2 * t
    return Clip("made", RIG, fps, q)


@pytest.mark.parametrize("ground_velocity", [False, True])
def test_ground_velocity_is_inertialized_only_when_asked(ground_velocity, stand):
    sim = _moving_clip(stand)
    fps = 240.0
    times, frames = simulated_frames(sim, fps)
    goal = sim.qpos[-1].copy()
    goal[7:10] += 0.1  # some offset, so there is a window
    v_goal = np.zeros(len(goal) - 1)
    v_goal[0:2] = (1.2, -0.3)  # the target walks off at 1.2 m/s, drifting right
    out = inertialize(RIG, sim, times, goal, v_goal, ground_velocity=ground_velocity)
    np.testing.assert_array_equal(out[-1], goal)  # ends on the goal pose either way
    v_last = (out[-1, :2] - out[-2, :2]) * fps
    want = (1.2, -0.3) if ground_velocity else (0.2, 0.0)
    np.testing.assert_allclose(v_last, want, atol=0.02)
    # continuous: the 1 m/s change is spread over the window (>= 0.2 s = 48 frames), no jump
    assert np.abs(np.diff(np.diff(out[:, :2], axis=0), axis=0)).max() * fps < 0.1


def test_planted_end_ends_on_the_placed_goal_pose(stand_crouch, solver):
    x = stand_crouch.initial_guess()
    clip = transition_clip(stand_crouch, x, fps=30)  # the default end
    assert clip.notes["end"] == "planted"
    rollout = stand_crouch.simulate(x[None])[0]
    res = stand_crouch.score(rollout)
    sim = Clip("s", RIG, 1 / stand_crouch.frame_dt, rollout.qpos[: res.i_max + 1])
    times = simulated_frames(sim, 30)[0]
    frames = sim_frames(solver.model, sim, times)[0]
    goal, W = planted_end(solver, frames, times, end_pose(stand_crouch, frames[-1]))
    np.testing.assert_allclose(clip.qpos[-1], goal, atol=1e-12)  # the goal pose, placed
    # the anchor foot ends where the simulation planted it when the window started: the
    # corner it turns about (to the goal's heading) stays put once the IK has faded in
    i = anchor_foot(solver, frames[-1])
    k0 = int(np.searchsorted(times, times[-1] - W, side="right"))
    assert i is not None and i in planted_feet(solver, frames[k0])
    leg = solver.legs[i]
    p0, r0 = solver.foot_frame(frames[k0], leg)
    c = pivot_corner(solver, leg, p0, r0, frames[k0, :2])
    corner = (p0 + r0 @ c)[:2]
    faded = k0 + int(np.ceil(RAMP_TIME * 30))
    assert faded < len(times) - 1
    moved = []
    for q in clip.qpos[faded:]:
        p, r = solver.foot_frame(q, leg)
        moved.append(np.linalg.norm((p + r @ c)[:2] - corner))
    assert moved[-1] < 1e-3  # the last frame: on the spot
    assert max(moved) < 2e-3  # on the way (the foot's small pitch change turns about the ankle)
    assert min(solver.lowest_point(q) for q in clip.qpos) > -0.005  # no body below ground


def test_pivot_corner_is_the_front_inner_sole_corner(solver, crouch):
    from pipeline.clipend.curves import heading_change, yaw_turn

    for leg in solver.legs:
        p, r = solver.foot_frame(crouch, leg)
        c = pivot_corner(solver, leg, p, r, crouch[:2])
        corners = solver.foot_corners(leg)
        world = p + corners @ r.T
        w = p + r @ c
        assert w[2] <= world[:, 2].min() + 0.005  # on the sole
        assert c[0] == pytest.approx(corners[:, 0].max())  # at the front (the ball)
        other = [x for x in world if abs(x[2] - w[2]) < 0.005 and np.linalg.norm(x - w) > 1e-6
                 and (r.T @ (x - p))[0] > c[0] - 1e-9]
        assert all(np.linalg.norm(w[:2] - crouch[:2]) <= np.linalg.norm(x[:2] - crouch[:2])
                   for x in other)  # the inner one
    assert heading_change(np.array([1.0, 0, 0]), np.array([0, 1.0, 0])) == pytest.approx(np.pi / 2)
    np.testing.assert_allclose(yaw_turn(np.array([1.0, 0, 0.3]), np.pi / 2), [0, 1.0, 0.3],
                               atol=1e-12)

