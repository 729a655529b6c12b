"""The crossfade baseline on hand-made clips, and its metrics (pipeline.quality.crossfade)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.clips import Clip, load_clip
from pipeline.rig import load_rig
from pipeline.quality.crossfade import Placement, blend_pose, crossfade_frames, heading, quat_mul
from pipeline.quality.kinematics import ClipKinematics
from pipeline.quality.metrics import foot_sliding, ground_penetration, seam_velocity_jump

FPS = 30.0


@pytest.fixture(scope="module")
def rig():
    return load_rig("humanoid30")


@pytest.fixture(scope="module")
def pose():
    return load_clip("stand").sample(1.0)


def _still(pose: np.ndarray, seconds: float = 2.0) -> Clip:
    return Clip("still", "humanoid30", FPS, np.tile(pose, (int(seconds * FPS) + 1, 1)))


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def test_placement_between_recovers_a_turn_and_a_shift(pose):
    placed = pose.copy()
    placed[:2] += [0.7, -0.2]
    placed[3:7] = quat_mul(_yaw_quat(np.radians(30)), pose[3:7])
    p = Placement.between(pose, placed)
    assert np.degrees(p.yaw) == pytest.approx(30.0)
    np.testing.assert_allclose(p.apply(pose), placed, atol=1e-12)
    assert heading(p.apply(pose)) == pytest.approx(heading(pose) + np.radians(30))


def test_crossfade_starts_on_the_source_and_ends_on_the_placed_target(pose):
    src = load_clip("stand")
    tgt = load_clip("crouch")
    place = Placement(np.radians(20), np.array([0.4, 0.1, 0.0]), np.zeros(3))
    frames = crossfade_frames(src, 1.0, tgt, 1.5, place, 25, FPS)
    assert frames.shape == (25, pose.shape[0])
    np.testing.assert_allclose(frames[0], src.sample(1.0), atol=1e-12)
    np.testing.assert_allclose(frames[-1], place.apply(tgt.sample(1.5)), atol=1e-12)
    # frame 12 of 24: w = 1/2; source at 1.4 s, target at 1.5 - 0.8 + 0.4 = 1.1 s
    mid = 0.5 * (src.sample(1.4)[7:] + place.apply(tgt.sample(1.1))[7:])
    np.testing.assert_allclose(frames[12, 7:], mid, atol=1e-12)
    assert np.linalg.norm(frames[12, 3:7]) == pytest.approx(1.0)


def test_clips_hold_their_ends_outside_their_range():
    still = np.zeros(37)
    still[3] = 1.0
    a = Clip("a", "humanoid30", FPS, np.tile(still, (4, 1)))  # 0.1 s long
    moved = still.copy()
    moved[7] = 0.5
    b = Clip("b", "humanoid30", FPS, np.tile(moved, (4, 1)))
    frames = crossfade_frames(a, 0.1, b, 0.0, Placement(0.0, np.zeros(3), np.zeros(3)), 11, FPS)
    np.testing.assert_allclose(frames[:, 7], np.linspace(0, 0.5, 11), atol=1e-12)


def test_blend_pose_slerps_the_root_and_lerps_the_rest(pose):
    other = pose.copy()
    other[3:7] = quat_mul(_yaw_quat(np.radians(90)), pose[3:7])
    other[7:] += 0.2
    mid = blend_pose(pose, other, 0.5)
    assert heading(mid) == pytest.approx(heading(pose) + np.radians(45))
    np.testing.assert_allclose(mid[7:], pose[7:] + 0.1)


def test_crossfade_into_a_pose_further_forward_slides_the_feet(rig, pose):
    """Stand still, then the same pose 0.3 m ahead: the crossfade drags the planted feet
    0.3 m in 1 s, i.e. 0.3 m/s, and the seams jump from and back to standing still."""
    src, tgt = _still(pose), _still(pose)
    place = Placement(0.0, np.array([0.3, 0.0, 0.0]), np.zeros(3))
    frames = crossfade_frames(src, 1.0, tgt, 1.0, place, 31, FPS)
    kin = ClipKinematics.of(rig, frames)
    assert foot_sliding(kin.foot_points, FPS) == pytest.approx(0.3, rel=1e-9)
    still = np.stack([kin.body_pos[0], kin.body_pos[0]])
    assert seam_velocity_jump(still, kin.body_pos[:2], FPS) == pytest.approx(0.3, rel=1e-9)
    assert ground_penetration(kin.lowest_z) == pytest.approx(0.0, abs=1e-9)


def test_crossfade_into_a_lower_pose_sinks_into_the_ground(rig, pose):
    src, tgt = _still(pose), _still(pose)
    place = Placement(0.0, np.array([0.0, 0.0, -0.04]), np.zeros(3))
    kin = ClipKinematics.of(rig, crossfade_frames(src, 1.0, tgt, 1.0, place, 16, FPS))
    assert ground_penetration(kin.lowest_z) == pytest.approx(0.04, abs=1e-9)
