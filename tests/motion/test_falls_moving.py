"""pipeline.motion.falls (did the clip fall) and pipeline.motion.moving (does it move)."""

import math

import numpy as np
import pytest

from pipeline.motion import ClipState, TransitionSpec
from pipeline.motion.falls import allowed_contacts, check_fall, hips_threshold
from pipeline.motion.moving import (
    INTO_MOTION_DEFAULTS, MOVING_DEFAULTS, MOVING_SPEED, STILL_DEFAULTS, defaults_for, state_speed,
)
from pipeline.paths import project_root


def test_hips_threshold_is_60_percent_of_standing_unless_the_target_is_lower():
    assert hips_threshold(0.98, 0.70) == pytest.approx(0.6 * 0.98)  # crouch: 71% of standing
    assert hips_threshold(0.70, 0.98) == pytest.approx(0.6 * 0.98)
    assert hips_threshold(0.98, 0.40) == pytest.approx(0.8 * 0.40)  # a sitting target


def test_hands_may_touch_only_when_the_goal_puts_them_on_the_ground():
    names = ("Hips", "LeftHand", "RightHand", "LeftFoot", "RightFoot")
    goal = np.array([[0, 0, 0.7], [0, 0, 0.05], [0, 0, 0.5], [0, 0, 0.05], [0, 0, 0.05]])
    assert allowed_contacts(names, ("LeftFoot", "RightFoot"), goal).tolist() == [
        False, True, False, True, True]


def test_check_fall_reports_the_first_bad_frame_and_why():
    allowed = np.array([False, False, True, True])
    names = ("Hips", "Head", "LeftFoot", "RightFoot")
    hips = np.array([0.95, 0.9, 0.8, 0.5])
    touch = np.zeros((4, 4), bool)
    touch[:, 2:] = True
    f = check_fall(hips, touch, allowed, 0.59, names)
    assert (f.fell, f.frame, f.min_hips) == (True, 3, 0.5)
    assert f.reason == "hips at 0.50 m, below 0.59 m"
    touch[1, 1] = True
    f = check_fall(hips, touch, allowed, 0.59, names)
    assert (f.fell, f.frame, f.reason) == (True, 1, "Head touched the ground")
    assert not check_fall(hips[:3], touch[:1].repeat(3, 0), allowed, 0.59, names).fell


@pytest.mark.parametrize("clip, at, bone_map, moves", [
    ("stand", 1.0, "", False), ("crouch", 0.0, "", False), ("walk", 0.8, "", True),
    ("examples/clips/RobotExpressive.glb#Walking", 0.5, "robot-expressive", True),
    ("examples/clips/RobotExpressive.glb#Idle", 0.0, "robot-expressive", False),
    ("examples/clips/cmu_walk.bvh", 1.0, "", True),
])
def test_which_states_move(clip, at, bone_map, moves):
    from pipeline.clips.bonemaps import EXAMPLE_MAPS

    if clip.startswith("examples/"):
        clip = str(project_root() / clip)
    bm = tuple(sorted(EXAMPLE_MAPS[bone_map].items())) if bone_map else ()
    assert (state_speed("humanoid30", clip, at, bm, 0.2) > MOVING_SPEED) == moves


def test_a_transition_moves_when_either_end_does():
    still = TransitionSpec(source=ClipState("stand", 1.0), target=ClipState("crouch", 0.0))
    out = TransitionSpec(source=ClipState("walk", 0.8), target=ClipState("crouch", 0.0))
    into = TransitionSpec(source=ClipState("crouch", 0.0), target=ClipState("walk", 0.8))
    assert defaults_for(still) == STILL_DEFAULTS
    assert defaults_for(out) == MOVING_DEFAULTS
    # into a moving target the pose goal stays at the core's 0.2 m (the velocity matters too)
    assert defaults_for(into) == INTO_MOTION_DEFAULTS
    assert INTO_MOTION_DEFAULTS.balance == MOVING_DEFAULTS.balance
    assert (INTO_MOTION_DEFAULTS.sigma_J, INTO_MOTION_DEFAULTS.sigma_P) == (1000.0, 0.2)
    assert STILL_DEFAULTS.balance is None and STILL_DEFAULTS.sigma_J == 100.0
    assert STILL_DEFAULTS.sigma_P == 0.2 and MOVING_DEFAULTS.sigma_P == 0.05
    assert MOVING_DEFAULTS.sigma_S == 0.3  # the foot-slip goal only out of motion
    assert math.isinf(STILL_DEFAULTS.sigma_S) and math.isinf(INTO_MOTION_DEFAULTS.sigma_S)
