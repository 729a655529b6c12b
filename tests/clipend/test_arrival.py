"""The arrival on a moving target (``pipeline.clipend.arrival``): the clip's last frames blend
into the target clip's own frames leading up to its enter time."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pipeline.clipend.arrival import arrive, run_in, target_moves
from pipeline.clipend.leg_ik import solver_for
from pipeline.clips import load_clip
from pipeline.motion import ClipState, TransitionSpec, build_problem

FPS = 30.0
TIMES = np.arange(16) / FPS  # a 0.5 s clip


def _into_walk(heading: float = 0.0):
    return build_problem(TransitionSpec(source=ClipState("stand", 1.0),
                                        target=ClipState("walk", 0.8), heading=heading))


@pytest.mark.parametrize("heading", [0.0, 90.0])
def test_the_run_in_is_the_walk_before_its_enter_time_placed_on_the_last_frame(heading):
    problem = _into_walk(heading)
    goal = problem.goal.state.qpos.copy()
    goal[:2] += [0.3, -0.2]  # wherever the clip's last frame stands
    frames = run_in(problem, TIMES, goal)
    np.testing.assert_allclose(frames[-1], goal, atol=1e-9)
    walk = load_clip("walk")
    # the same joint angles as the walk's own frames, 1/30 s apart, up to its enter time
    np.testing.assert_allclose(frames[:, 7:], [walk.sample(0.8 - (TIMES[-1] - t))[7:]
                                               for t in TIMES], atol=1e-12)
    # its root travels as the walk's does, turned with the goal
    step = np.linalg.norm(frames[-1, :2] - frames[-2, :2])
    assert step == pytest.approx(np.linalg.norm(walk.sample(0.8)[:2] -
                                                walk.sample(0.8 - 1 / FPS)[:2]), rel=1e-9)


def test_arriving_keeps_the_start_and_the_last_frame_and_hands_over_the_targets_motion():
    problem = _into_walk()
    model = solver_for(problem.rig.name).model
    goal = problem.goal.state.qpos
    target = run_in(problem, TIMES, goal)
    still = np.repeat(goal[None], len(TIMES), axis=0)  # a clip standing on the goal pose
    out = arrive(model, still, TIMES, target, span=0.3)
    np.testing.assert_allclose(out[:6], still[:6])  # before the last 0.3 s: unchanged
    np.testing.assert_allclose(out[-1], goal, atol=1e-9)
    # the last frame step is the run-in's: the clip moves as the walk does into its enter frame
    v_out, v_in = np.zeros(model.nv), np.zeros(model.nv)
    mujoco.mj_differentiatePos(model, v_out, 1 / FPS, out[-2], out[-1])
    mujoco.mj_differentiatePos(model, v_in, 1 / FPS, target[-2], target[-1])
    np.testing.assert_allclose(v_out, v_in, atol=0.05 * np.abs(v_in).max())
    assert np.abs(v_in).max() > 1.0  # the walk's swinging leg, rad/s


def test_only_a_moving_target_is_arrived_on(stand_crouch):
    assert target_moves(_into_walk(), FPS)
    assert not target_moves(stand_crouch, FPS)


def test_the_cut_search_builds_every_end_variant_unbounded_first(stand_crouch):
    """Into a walk: no arrival and the arrival, each unbounded, then each with the velocity
    term's bound; into a still pose no arrival; the thesis's linear end as it is."""
    from pipeline.clipend.arrival import ARRIVAL_TIME
    from pipeline.export.cut import WINDUP, end_variants

    assert end_variants(_into_walk(), "planted", FPS) == (
        (0.0, None), (ARRIVAL_TIME, None), (0.0, WINDUP), (ARRIVAL_TIME, WINDUP))
    assert end_variants(stand_crouch, "planted", FPS) == ((0.0, None), (0.0, WINDUP))
    assert end_variants(stand_crouch, "linear", FPS) == ((0.0, None),)
