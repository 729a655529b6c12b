"""BVH export: hierarchy, channels, offsets, units, frame time, and the round trip."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.clips import Kinematics, load_clip
from pipeline.clips.bvh import load_bvh_clip, read_bvh
from pipeline.errors import ConfigError
from pipeline.export.bvh import bvh_text, write_bvh
from pipeline.rig import load_rig

RIG = load_rig("humanoid30")


def test_hierarchy_channels_and_units(tmp_path):
    walk = load_clip("walk")
    bvh = read_bvh(write_bvh(walk, tmp_path / "walk.bvh"))
    joints = {j.name: j for j in bvh.joints}
    assert set(joints) == set(RIG.bone_names)
    assert bvh.joints[0].name == "Hips" and len(bvh.joints[0].channels) == 6
    assert bvh.joints[0].channels[:3] == ("Xposition", "Yposition", "Zposition")
    assert all(len(j.channels) == 3 and all(c.endswith("rotation") for c in j.channels)
               for j in bvh.joints[1:])
    np.testing.assert_allclose(joints["Spine"].offset, [0, 8, 0])  # cm, Y up
    np.testing.assert_allclose(joints["LeftUpperArm"].offset, [19, 37, 0])  # left is +X
    assert joints["Spine"].rotation_order == "XZY"  # bend, side, twist as the rig's hinges
    ends = {j.name for j in bvh.joints if j.end_site is not None}
    assert ends == {"Head", "LeftHand", "RightHand", "LeftFoot", "RightFoot"}
    assert joints["LeftFoot"].end_site[2] > 15, "toe tip forward (+Z), in cm"
    assert bvh.frame_time == pytest.approx(1 / 60) and bvh.fps == 60.0
    assert len(bvh.frames) == walk.n_frames
    np.testing.assert_allclose(bvh.frames[:, 1], walk.qpos[:, 2] * 100, atol=1e-5)


def test_channels_are_the_hinge_angles(tmp_path):
    crouch = load_clip("crouch")
    bvh = read_bvh(write_bvh(crouch, tmp_path / "c.bvh"))
    knee = next(j for j in bvh.joints if j.name == "LeftLowerLeg")
    got = bvh.frames[:, knee.first]
    want = np.degrees(crouch.qpos[:, 7 + RIG.joint_names.index("LeftLowerLeg_flex")])
    np.testing.assert_allclose(got, want, atol=1e-5)
    np.testing.assert_allclose(bvh.frames[:, knee.first + 1:knee.first + 3], 0.0)


def test_metres_with_scale_one():
    text = bvh_text(load_clip("stand"), scale=1.0)
    assert "OFFSET 0.000000 0.080000 0.000000" in text
    with pytest.raises(ConfigError, match="scale"):
        bvh_text(load_clip("stand"), scale=0.0)


@pytest.mark.parametrize("scale", [100.0, 1.0])
@pytest.mark.parametrize("name", ["walk", "crouch"])
def test_round_trip_through_bvh(tmp_path, name, scale):
    clip = load_clip(name)
    back = load_bvh_clip(write_bvh(clip, tmp_path / f"{name}.bvh", scale=scale))
    assert back.fps == clip.fps and back.n_frames == clip.n_frames
    assert np.abs(back.qpos[:, 7:] - clip.qpos[:, 7:]).max() < 1e-4
    kin = Kinematics(RIG)
    err = max(np.abs(kin.body_pos(a) - kin.body_pos(b)).max() for a, b in zip(back.qpos, clip.qpos))
    assert err < 1e-4
