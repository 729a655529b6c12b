"""Retargeting: hinge solving, frames and units, rest-pose alignment, clamping, bone maps."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.clips import load_clip
from pipeline.clips.bonemaps import normalize_name, resolve_bone_map
from pipeline.clips.clip import Clip
from pipeline.clips.retarget import (
    SourceMotion, hinge_rotation, local_rotations, retarget, rig_skeleton, solve_hinges,
)
from pipeline.errors import BoneMapError

SK = rig_skeleton("humanoid30")


def test_solve_hinges_is_exact_inside_the_limits():
    rng = np.random.default_rng(3)
    for b in range(1, len(SK.names)):
        lo, hi = SK.ranges[b][:, 0], SK.ranges[b][:, 1]
        angles = rng.uniform(lo, hi, size=(200, len(lo)))
        got = solve_hinges(hinge_rotation(SK.axes[b], angles), SK.axes[b], SK.ranges[b])
        np.testing.assert_allclose(got, angles, atol=1e-9, err_msg=SK.names[b])


def test_second_solution_used_when_the_middle_angle_passes_90_degrees():
    b = SK.bone_index("LeftUpperArm")  # frontback (the middle hinge) reaches 110 degrees
    angles = np.radians([[20.0, 105.0, 10.0]])
    got = solve_hinges(hinge_rotation(SK.axes[b], angles), SK.axes[b], SK.ranges[b])
    np.testing.assert_allclose(got, angles, atol=1e-9)


def as_source(clip: Clip, *, frame: Rotation = Rotation.identity(), scale: float = 1.0,
              rest_turn: dict[str, Rotation] | None = None, into_rest: bool = True
              ) -> SourceMotion:
    """The clip as a file would hold it: world transforms of the rig's bones, expressed in
    another frame (``frame``: rig -> file), units (``scale``: file units per metre), and with
    some bones' rest pose turned (``rest_turn``: an A-pose). ``into_rest``: the turn is the
    bones' rest rotation (glTF-style); else the rest rotations stay identity and the frames
    carry the inverse turn (BVH-style)."""
    rest_turn = rest_turn or {}
    rots = local_rotations(SK, clip.qpos)
    world, pos = [rots[0]], [clip.qpos[:, :3]]
    rest = SK.rest_pos.copy()
    for b in range(1, len(SK.names)):
        p = SK.parent[b]
        world.append(world[p] * rots[b])
        pos.append(pos[p] + world[p].apply(SK.rest_pos[b] - SK.rest_pos[p]))
    for name, turn in rest_turn.items():  # rotate the rest of this bone's chain about its root
        b = SK.bone_index(name)
        chain = [c for c in range(len(SK.names)) if _descends(c, b)]
        rest[chain] = SK.rest_pos[b] + turn.apply(SK.rest_pos[chain] - SK.rest_pos[b])
    rest_rot = [Rotation.identity() for _ in SK.names]
    for name, turn in rest_turn.items():
        for c in (c for c in range(len(SK.names)) if _descends(c, SK.bone_index(name))):
            if into_rest:
                rest_rot[c] = turn
            else:
                world[c] = world[c] * turn.inv()
    return SourceMotion(
        SK.names, tuple(int(p) for p in SK.parent), scale * frame.apply(rest),
        np.stack([(frame * r).as_quat() for r in rest_rot]),
        scale * frame.apply(np.stack(pos, axis=1).reshape(-1, 3)).reshape(clip.n_frames, -1, 3),
        np.stack([(frame * w).as_quat() for w in world], axis=1), clip.fps, "test", "test")


def _descends(c: int, b: int) -> bool:
    while c >= 0:
        if c == b:
            return True
        c = SK.parent[c]
    return False


FRAMES = {
    "y-up, facing +Z (glTF)": Rotation.from_matrix([[0, 1, 0], [0, 0, 1], [1, 0, 0]]),
    "z-up, facing -Y": Rotation.from_euler("z", -90, degrees=True),
    "y-up, facing -X": Rotation.from_euler("zx", [180, 90], degrees=True),
}


@pytest.mark.parametrize("name", FRAMES)
@pytest.mark.parametrize("scale", [1.0, 100.0, 1 / 0.0254])
def test_any_frame_and_unit_maps_back_exactly(name, scale):
    walk = load_clip("walk")
    clip = retarget(as_source(walk, frame=FRAMES[name], scale=scale))
    assert clip.notes["retarget"]["same_skeleton"]
    np.testing.assert_allclose(clip.qpos, walk.qpos, atol=1e-9)


def test_root_height_is_scaled_to_the_rig_legs():
    crouch = load_clip("crouch")
    tall = as_source(crouch, scale=1.3)  # a 2.3 m person in metres
    tall = SourceMotion(*[getattr(tall, f) for f in ("names", "parents", "rest_pos", "rest_rot",
                                                     "pos", "rot", "fps", "source", "fmt")],
                        unit=1.0)
    clip = retarget(tall)
    assert clip.notes["retarget"]["scale"] == pytest.approx(1 / 1.3)
    np.testing.assert_allclose(clip.qpos[:, 2], crouch.qpos[:, 2], atol=1e-9)


ARMS_DOWN = {"LeftUpperArm": Rotation.from_euler("x", -45, degrees=True),
             "RightUpperArm": Rotation.from_euler("x", 45, degrees=True)}


@pytest.mark.parametrize("into_rest", [True, False], ids=["rest-rotations", "bvh-style"])
def test_a_pose_source_maps_like_a_t_pose(into_rest):
    walk = load_clip("walk")
    source = as_source(walk, frame=FRAMES["y-up, facing +Z (glTF)"], rest_turn=ARMS_DOWN,
                       into_rest=into_rest)
    clip = retarget(source, ground=False)
    assert not clip.notes["retarget"]["same_skeleton"]
    np.testing.assert_allclose(clip.qpos, walk.qpos, atol=1e-9)


def test_angles_beyond_the_limits_are_clamped_and_reported():
    stand = load_clip("stand")
    q = stand.qpos.copy()
    knee = 7 + SK.rig.joint_names.index("LeftLowerLeg_flex")
    q[:10, knee] = -0.2  # hyperextended knee for 10 frames (the limit is 0)
    clip = retarget(as_source(Clip("bent", "humanoid30", stand.fps, q)))
    report = clip.notes["retarget"]
    assert report["clamped"] == {"LeftLowerLeg_flex": {"max_deg": pytest.approx(11.459, abs=1e-3),
                                                      "frames": 10}}
    assert report["max_clamp_deg"] == pytest.approx(11.459, abs=1e-3)
    assert np.all(clip.qpos[:, knee] >= 0.0)


def test_ground_shift_puts_feet_on_the_ground():
    stand = load_clip("stand")
    source = as_source(stand, rest_turn=ARMS_DOWN)  # not the rig's own skeleton
    source.pos[..., 2] += 0.3  # floating 30 cm
    clip = retarget(source)
    assert clip.notes["retarget"]["ground_shift_m"] == pytest.approx(-0.3, abs=1e-3)
    np.testing.assert_allclose(clip.qpos[:, 2], stand.qpos[:, 2], atol=1e-3)


MIXAMO = ["Hips", "Spine", "Spine1", "Spine2", "Neck", "Head", "LeftArm", "LeftForeArm",
          "LeftHand", "RightArm", "RightForeArm", "RightHand", "LeftUpLeg", "LeftLeg",
          "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot"]


@pytest.mark.parametrize("prefix", ["mixamorig:", "mixamorig", "mixamorig1:"])
def test_mixamo_names(prefix):
    names = [prefix + n for n in MIXAMO]
    m = resolve_bone_map(names, SK.names, None, source="x")
    assert m.kind == "mixamo" and not m.unmapped
    assert m.rig_to_source["Spine"] == prefix + "Spine2"
    assert m.rig_to_source["LeftUpperLeg"] == prefix + "LeftUpLeg"


def test_cmu_and_mecanim_names():
    cmu = resolve_bone_map(["Hips", "LHipJoint", "LowerBack", "Spine", "Spine1"] + MIXAMO[4:],
                           SK.names, None, source="x")
    assert cmu.kind == "cmu" and cmu.rig_to_source["Spine"] == "Spine1"
    mecanim = ["Hips", "Spine", "Chest", "UpperChest", "Neck", "Head"] + \
        [s + b for s in ("Left", "Right") for b in ("UpperArm", "LowerArm", "Hand", "UpperLeg",
                                                    "LowerLeg", "Foot")]
    m = resolve_bone_map(["rig:" + n for n in mecanim], SK.names, None, source="x")
    assert m.kind == "mecanim" and m.rig_to_source["Spine"] == "rig:UpperChest"
    assert normalize_name("mixamorig:Left_Up-Leg") == "leftupleg"


def test_user_map_wins_and_is_checked():
    names = [n for n in MIXAMO if n != "Spine2"]
    m = resolve_bone_map(names, SK.names, {"Spine": "Spine"}, source="x")
    assert m.kind == "user+cmu" and m.rig_to_source["Spine"] == "Spine"
    with pytest.raises(BoneMapError, match="mapped twice"):
        resolve_bone_map(names, SK.names, {"Spine": "Spine", "Spine1": "Spine"}, source="x")
    with pytest.raises(BoneMapError, match="lacks: 'Pelvis'") as info:
        resolve_bone_map(names, SK.names, {"Pelvis": "Hips"}, source="f.bvh")
    assert info.value.field == "bone_map.Pelvis" and info.value.source == "f.bvh"
