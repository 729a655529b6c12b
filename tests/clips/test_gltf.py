"""glTF/GLB import: RobotExpressive (real data), .gltf JSON files, samplers, bad input."""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np
import pytest

from pipeline.clips import Kinematics, load_clip
from pipeline.clips.bonemaps import ROBOT_EXPRESSIVE
from pipeline.clips.gltf import load_gltf_clip, read_gltf, sample_channel
from pipeline.errors import BoneMapError, ClipError
from pipeline.export.glb import glb_bytes, gltf_document
from pipeline.rig import load_rig

DATA = Path(__file__).resolve().parents[2] / "examples" / "clips"
ROBOT = DATA / "RobotExpressive.glb"
ANIMATIONS = ["Dance", "Death", "Idle", "Jump", "No", "Punch", "Running", "Sitting", "Standing",
              "ThumbsUp", "Walking", "WalkJump", "Wave", "Yes"]


def robot(animation: str):
    return load_gltf_clip(ROBOT, animation=animation, bone_map=ROBOT_EXPRESSIVE)


def body_positions(clip, frame: int) -> dict[str, np.ndarray]:
    rig = load_rig(clip.rig)
    return dict(zip(rig.bone_names, Kinematics(rig).body_pos(clip.qpos[frame])))


def test_robot_animations_listed():
    doc = read_gltf(ROBOT)
    assert doc.animation_names == ANIMATIONS
    clip = robot("Walking")
    assert clip.notes["source"]["animations"] == ANIMATIONS
    assert clip.notes["source"]["animation"] == "Walking" and clip.fps == 24.0
    assert clip.notes["retarget"]["coverage"] == "15/15 rig bones"


def test_robot_idle_pose_is_sane():
    clip = robot("Idle")
    p = body_positions(clip, clip.n_frames // 2)
    for foot in ("LeftFoot", "RightFoot"):
        assert p[foot][2] < p["Hips"][2] - 0.6, "feet below the hips"
        assert 0.03 < p[foot][2] < 0.12, "ankles at standing height: both feet on the ground"
    assert p["Head"][2] > p["Spine"][2] + 0.3, "head above the chest"
    assert p["LeftHand"][1] > 0 > p["RightHand"][1], "left is +Y"
    assert abs(clip.notes["retarget"]["ground_shift_m"]) < 0.1


def test_robot_sitting_lowers_the_hips():
    clip = robot("Sitting")
    first, last = body_positions(clip, 0), body_positions(clip, clip.n_frames - 1)
    assert last["Hips"][2] < first["Hips"][2] - 0.2
    assert last["Head"][2] > last["Hips"][2] + 0.4


def test_load_clip_with_animation_suffix():
    clip = load_clip(f"{ROBOT}#Standing", bone_map=ROBOT_EXPRESSIVE)
    assert clip.name == "Standing" and clip.notes["source"]["format"] == "gltf"


def test_robot_maps_as_its_example_map_without_one():
    """The Blender-style names and the hierarchy find RobotExpressive's map by themselves
    (tests/clips/test_bonemaps.py checks how); the clip is the one its example map gives."""
    auto = load_gltf_clip(ROBOT, animation="Idle")
    np.testing.assert_array_equal(auto.qpos, robot("Idle").qpos)


def test_bone_map_naming_missing_bones():
    bone_map = {**ROBOT_EXPRESSIVE, "Pelvis": "Hips"}
    bone_map.pop("Body")
    with pytest.raises(BoneMapError, match="lacks: 'Pelvis'") as info:
        load_gltf_clip(ROBOT, animation="Idle", bone_map=bone_map)
    assert info.value.field == "bone_map.Pelvis" and info.value.source == str(ROBOT)
    with pytest.raises(BoneMapError, match="not a rig bone"):
        load_gltf_clip(ROBOT, animation="Idle", bone_map={**ROBOT_EXPRESSIVE, "Neck": "Nek"})


def test_unknown_animation_lists_the_existing_ones():
    with pytest.raises(ClipError, match="did you mean 'Walking'.*Dance, Death, Idle") as info:
        load_gltf_clip(ROBOT, animation="Walkin", bone_map=ROBOT_EXPRESSIVE)
    assert info.value.source == str(ROBOT) and "Walkin" in info.value.field


def glb_from(doc: dict, blob: bytes) -> bytes:
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    blob += b"\0" * (-len(blob) % 4)
    return b"".join([struct.pack("<4sII", b"glTF", 2, 28 + len(text) + len(blob)),
                     struct.pack("<I4s", len(text), b"JSON"), text,
                     struct.pack("<I4s", len(blob), b"BIN\0"), blob])


def test_glb_without_animations(tmp_path):
    doc, blob = gltf_document([load_clip("stand")])
    doc.pop("animations")
    path = tmp_path / "still.glb"
    path.write_bytes(glb_from(doc, blob))
    with pytest.raises(ClipError, match="no animations") as info:
        load_gltf_clip(path)
    assert info.value.source == str(path) and info.value.field == "animations"


def test_gltf_json_with_data_uri_round_trips(tmp_path):
    walk = load_clip("walk")
    doc, blob = gltf_document([walk])
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + \
        base64.b64encode(blob).decode()
    path = tmp_path / "walk.gltf"
    path.write_text(json.dumps(doc))
    clip = load_clip(f"{path}#{walk.name}")
    assert clip.notes["retarget"]["same_skeleton"]
    np.testing.assert_allclose(clip.qpos[:, 7:], walk.qpos[:, 7:], atol=1e-5)


def test_external_bin_buffer(tmp_path):
    doc, blob = gltf_document([load_clip("crouch")])
    doc["buffers"][0]["uri"] = "crouch.bin"
    (tmp_path / "crouch.bin").write_bytes(blob)
    (tmp_path / "crouch.gltf").write_text(json.dumps(doc))
    assert load_gltf_clip(tmp_path / "crouch.gltf").n_frames == load_clip("crouch").n_frames


def test_neither_glb_nor_gltf(tmp_path):
    path = tmp_path / "fake.glb"
    path.write_text("HIERARCH\nnot a model\n")
    with pytest.raises(ClipError, match="neither a GLB") as info:
        load_gltf_clip(path)
    assert info.value.source == str(path)


def test_sample_channel_modes():
    times = np.array([0.0, 1.0])
    values = np.array([[0.0, 0.0, 0.0], [2.0, 4.0, 6.0]])
    t = np.array([0.0, 0.25, 1.0, 2.0])
    np.testing.assert_allclose(sample_channel(times, values, "LINEAR", "translation", t)[:, 0],
                               [0, 0.5, 2, 2])
    np.testing.assert_allclose(sample_channel(times, values, "STEP", "translation", t)[:, 0],
                               [0, 0, 2, 2])
    cubic = np.stack([np.zeros(3), values[0], np.zeros(3), np.zeros(3), values[1], np.zeros(3)])
    got = sample_channel(times, cubic, "CUBICSPLINE", "translation", np.array([0.5]))
    np.testing.assert_allclose(got[0], values[1] / 2)  # symmetric Hermite, zero tangents
    quats = np.array([[0, 0, 0, 1.0], [0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)]])
    half = sample_channel(times, quats, "LINEAR", "rotation", np.array([0.5]))[0]
    np.testing.assert_allclose(half, [0, 0, np.sin(np.pi / 8), np.cos(np.pi / 8)], atol=1e-12)


def test_glb_bytes_of_own_export_import_exactly(tmp_path):
    crouch = load_clip("crouch")
    path = tmp_path / "crouch.glb"
    path.write_bytes(glb_bytes(crouch))
    clip = load_gltf_clip(path)
    assert clip.notes["retarget"]["ground_shift_m"] == 0.0
    np.testing.assert_allclose(clip.qpos[:, :3], crouch.qpos[:, :3], atol=1e-6)
