"""Motion metrics on hand-made clips with known answers (pipeline.quality.metrics)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.clips import load_clip
from pipeline.rig import load_rig
from pipeline.quality.kinematics import ClipKinematics
from pipeline.quality.metrics import (
    clip_metrics, end_pose_error, foot_sliding, ground_penetration, mean_squared_jerk,
    seam_velocity_jump,
)

FPS = 30.0


@pytest.fixture(scope="module")
def rig():
    return load_rig("humanoid30")


@pytest.fixture(scope="module")
def stand_pose():
    """A standing frame whose lowest foot corner rests exactly on z = 0."""
    return load_clip("stand").sample(1.0)


def _moving(pose: np.ndarray, n: int, velocity: np.ndarray) -> np.ndarray:
    """n frames of ``pose`` with the root moving at ``velocity`` (3,) m/s."""
    t = np.arange(n) / FPS
    q = np.tile(pose, (n, 1))
    q[:, :3] += t[:, None] * velocity
    return q


def test_foot_sliding_at_a_known_speed(rig, stand_pose):
    kin = ClipKinematics.of(rig, _moving(stand_pose, 31, np.array([0.6, 0.0, 0.0])))
    assert foot_sliding(kin.foot_points, FPS) == pytest.approx(0.6, rel=1e-9)
    sideways = ClipKinematics.of(rig, _moving(stand_pose, 31, np.array([0.3, -0.4, 0.0])))
    assert foot_sliding(sideways.foot_points, FPS) == pytest.approx(0.5, rel=1e-9)


def test_still_feet_do_not_slide_and_lifted_feet_are_not_grounded(rig, stand_pose):
    still = ClipKinematics.of(rig, _moving(stand_pose, 10, np.zeros(3)))
    assert foot_sliding(still.foot_points, FPS) == pytest.approx(0.0, abs=1e-12)
    lifted = stand_pose.copy()
    lifted[2] += 0.05  # 5 cm in the air: above the 2 cm contact band
    air = ClipKinematics.of(rig, _moving(lifted, 10, np.array([1.0, 0, 0])))
    assert math.isnan(foot_sliding(air.foot_points, FPS))


def test_a_foot_rolling_over_its_toe_edge_is_not_sliding():
    corners = np.array([[x, y, 0.0] for x in (0.0, 0.2) for y in (-0.05, 0.05)])
    frames = []
    for angle in np.linspace(0.0, 0.3, 10):  # heel rises about the toe edge at x = 0.2
        c, s = np.cos(angle), np.sin(angle)
        rel = corners - [0.2, 0.0, 0.0]
        frames.append(np.stack([0.2 + c * rel[:, 0], rel[:, 1], -s * rel[:, 0]], axis=1))
    pts = np.array(frames)[:, None]  # (F, 1 foot, 4, 3)
    assert foot_sliding(pts, FPS) == pytest.approx(0.0, abs=1e-12)


def test_ground_penetration_of_a_root_sinking_by_a_known_depth(rig, stand_pose):
    depth = 0.035
    q = _moving(stand_pose, 16, np.array([0.0, 0.0, -depth * FPS / 15]))
    kin = ClipKinematics.of(rig, q)
    assert kin.lowest_z[0] == pytest.approx(0.0, abs=1e-9)
    assert ground_penetration(kin.lowest_z) == pytest.approx(depth, abs=1e-9)
    assert ground_penetration(np.array([0.01, 0.2])) == 0.0


def test_end_pose_error_ignores_placement_and_measures_shape():
    rng = np.random.default_rng(2)
    pose = rng.random((15, 3))
    assert end_pose_error(pose + [3.0, -1.0, 0.5], pose) == pytest.approx(0.0, abs=1e-12)
    bent = pose.copy()
    bent[4] += [0.0, 0.3, 0.4]  # one of 15 bones off by 0.5 m
    assert end_pose_error(bent, pose) == pytest.approx(0.5 / 15)


def test_seam_velocity_jump():
    b = 4
    before = np.stack([np.zeros((b, 3)), np.full((b, 3), [0.1, 0.0, 0.0])])  # 3 m/s in x
    after = np.stack([np.zeros((b, 3)), np.full((b, 3), [0.0, 0.04, 0.0])])  # 1.2 m/s in y
    assert seam_velocity_jump(before, after, FPS) == pytest.approx(math.hypot(3.0, 1.2))
    assert seam_velocity_jump(before, before + 7.0, FPS) == pytest.approx(0.0, abs=1e-9)


def test_mean_squared_jerk_of_a_cubic():
    c = 2.0
    t = np.arange(20) / FPS
    p = np.zeros((20, 3, 3))
    p[:, :, 0] = (c * t ** 3)[:, None]  # jerk = 6 c in x for every bone
    assert mean_squared_jerk(p, FPS) == pytest.approx((6 * c) ** 2, rel=1e-6)
    assert mean_squared_jerk(p[:, :, :] * 0 + 1.0, FPS) == 0.0
    assert math.isnan(mean_squared_jerk(p[:3], FPS))


def test_clip_metrics_of_a_one_frame_clip_is_a_cut(rig, stand_pose):
    kin = ClipKinematics.of(rig, stand_pose[None])
    before = np.stack([kin.body_pos[0] - [0.01, 0, 0], kin.body_pos[0]])
    after = np.stack([kin.body_pos[0], kin.body_pos[0]])
    m = clip_metrics(body_pos=kin.body_pos, foot_points=kin.foot_points, lowest_z=kin.lowest_z,
                     fps=FPS, end_body_pos=kin.body_pos[0], goal_body_pos=kin.body_pos[0],
                     before=before, after=after)
    assert m.seam_in == pytest.approx(0.3) and m.seam_out == pytest.approx(0.3)
    assert math.isnan(m.jerk) and math.isnan(m.foot_sliding)
    assert m.end_pose_error == 0.0
