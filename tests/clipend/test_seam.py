"""The velocity the planted end hands over to the target (``pipeline.clipend.seam``): the target
clip's own over its first frame, turned like the goal."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pipeline.clipend.leg_ik import solver_for
from pipeline.clipend.seam import target_velocity
from pipeline.clips import load_clip
from pipeline.motion import ClipState, TransitionSpec, build_problem

DT = 1.0 / 30.0


def _into_walk(heading: float = 0.0):
    return build_problem(TransitionSpec(source=ClipState("stand", 1.0),
                                        target=ClipState("walk", 0.8), heading=heading))


def test_into_a_walk_it_is_the_walks_next_frame_step_not_the_goal_states_average():
    problem = _into_walk()
    model = solver_for(problem.rig.name).model
    v = target_velocity(problem, model, DT)
    walk = load_clip("walk")
    expected = np.zeros(model.nv)
    mujoco.mj_differentiatePos(model, expected, DT, walk.sample(0.8), walk.sample(0.8 + DT))
    np.testing.assert_allclose(v[2:], expected[2:], atol=1e-9)  # all but the turned ground part
    assert np.linalg.norm(v[:2]) == pytest.approx(np.linalg.norm(expected[:2]))
    assert np.linalg.norm(v[:2]) > 0.5  # walking speed, m/s
    # a frame's step differs from the velocity goal's 0.2 s average on the swinging limbs
    assert np.abs(v[6:] - problem.goal.state.qvel[6:]).max() > 0.5


def test_the_ground_velocity_turns_with_the_goal():
    straight, turned = _into_walk(0.0), _into_walk(90.0)
    model = solver_for("humanoid30").model
    a, b = target_velocity(straight, model, DT), target_velocity(turned, model, DT)
    np.testing.assert_allclose(b[:2], [-a[1], a[0]], atol=1e-9)
    np.testing.assert_allclose(b[2:], a[2:], atol=1e-9)


def test_into_a_still_pose_it_is_nearly_still(stand_crouch):
    v = target_velocity(stand_crouch, solver_for("humanoid30").model, DT)
    assert np.abs(v).max() < 0.5 and np.linalg.norm(v[:3]) < 0.05


def test_at_the_clips_last_frame_it_is_the_step_into_it():
    problem = build_problem(TransitionSpec(source=ClipState("stand", 1.0),
                                           target=ClipState("walk", load_clip("walk").duration)))
    v = target_velocity(problem, solver_for("humanoid30").model, DT)
    assert np.isfinite(v).all() and np.linalg.norm(v[:2]) > 0.5
