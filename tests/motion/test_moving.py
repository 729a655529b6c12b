"""pipeline.motion.moving: a state's motion speed, from the root's and the feet's motion over a
window of its clip, and which states the defaults policy calls moving by it."""

import numpy as np
import pytest

from pipeline.clips import Kinematics, load_clip
from pipeline.clips.bonemaps import EXAMPLE_MAPS
from pipeline import defaults as policy
from pipeline.motion.moving import frame_speeds, motion_speed, state_speed, window_times
from pipeline.motion.scene import build_model
from pipeline.paths import project_root
from pipeline.rig import load_rig

ROBOT = "examples/clips/RobotExpressive.glb#"


def test_the_window_is_clamped_to_the_clip():
    t = window_times(0.4, 0.42, window=0.1, step=0.01)
    assert t[0] == pytest.approx(0.3) and t[-1] == pytest.approx(0.42)
    assert np.all(np.diff(t) > 0)
    assert window_times(0.0, 0.0).tolist() == [0.0, 0.0]  # a one-instant clip


def test_frame_speed_is_the_root_or_the_mean_foot_speed_whichever_is_larger():
    times = np.array([0.0, 0.5, 1.0])
    pos = np.zeros((3, 3, 3))  # bones: root, left foot, right foot
    pos[:, 0, 0] = [0.0, 0.1, 0.2]  # root at 0.2 m/s
    pos[:, 1, 1] = [0.0, 0.5, 1.0]  # one foot at 1 m/s, the other still: mean 0.5
    assert frame_speeds(pos, times, [1, 2]) == pytest.approx([0.5, 0.5, 0.5])
    pos[:, 1] = 0.0
    assert frame_speeds(pos, times, [1, 2]) == pytest.approx([0.2, 0.2, 0.2])
    pos[:, :, 2] = times[:, None, None][:, :, 0] * 5.0  # vertical motion does not count
    assert frame_speeds(pos, times, [1, 2]) == pytest.approx([0.2, 0.2, 0.2])
    assert frame_speeds(pos[:2], np.array([1.0, 1.0]), [1, 2]).tolist() == [0.0, 0.0]


@pytest.fixture(scope="module")
def kin():
    rig = load_rig("humanoid30")
    return Kinematics(rig, build_model("humanoid30")), [rig.bone_names.index(f) for f in rig.feet]


@pytest.mark.parametrize("clip, at, moving", [
    ("stand", 1.0, False), ("crouch", 0.0, False), ("walk", 0.8, True),
    (ROBOT + "Idle", 0.0, False), (ROBOT + "Walking", 0.5, True),
    (ROBOT + "Running", 0.2083, True), ("examples/clips/cmu_walk.bvh", 1.5, True),
    # the end of a sit-down: the drop into the seat is over (an instant's 0.2 s backward
    # difference still says 0.68 m/s)
    (ROBOT + "Sitting", 0.4, False),
    (ROBOT + "Sitting", 0.2, True),  # the middle of it: the hips travel back 1.5 m/s
])
def test_which_states_move(kin, clip, at, moving):
    k, feet = kin
    bone_map = None
    if clip.startswith("examples/"):
        bone_map = EXAMPLE_MAPS["robot-expressive"] if "Robot" in clip else None
        clip = str(project_root() / clip)
    speed = motion_speed(load_clip(clip, rig="humanoid30", bone_map=bone_map), at, k, feet)
    assert (speed > policy.MOVING_SPEED) == moving
    assert abs(speed - policy.MOVING_SPEED) > 0.15  # decided with a margin, not by a hair
    if at == 0.4:  # the policy's classifier measures the same
        motion = policy.classify("humanoid30", _state(clip, at), _state("stand", 1.0))
        assert motion.case == policy.STILL and motion.source_speed == pytest.approx(speed)


def _state(clip, at):
    from pipeline.motion import ClipState

    bm = tuple(sorted(EXAMPLE_MAPS["robot-expressive"].items())) if "Robot" in clip else ()
    return ClipState(clip, at, bm)
