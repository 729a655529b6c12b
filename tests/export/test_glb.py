"""GLB export: structure (read back with pygltflib, an independent reader), frame
conventions, the Khronos glTF-Validator on every kind of file written, and the round trip."""

from __future__ import annotations

import numpy as np
import pygltflib
import pytest

from pipeline.clips import Kinematics, load_clip
from pipeline.clips.gltf import load_gltf_clip
from pipeline.export.glb import glb_bytes
from pipeline.rig import load_rig

RIG = load_rig("humanoid30")


def read(path) -> pygltflib.GLTF2:
    return pygltflib.GLTF2().load(str(path))


def accessor(g: pygltflib.GLTF2, index: int) -> np.ndarray:
    acc = g.accessors[index]
    view = g.bufferViews[acc.bufferView]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[acc.type]
    dtype = {5126: np.float32, 5121: np.uint8, 5123: np.uint16, 5125: np.uint32}[acc.componentType]
    data = np.frombuffer(g.binary_blob(), dtype=dtype, count=acc.count * width,
                         offset=view.byteOffset + (acc.byteOffset or 0))
    return data.reshape(acc.count, width)


@pytest.fixture(scope="module")
def walk_glb(tmp_path_factory):
    path = tmp_path_factory.mktemp("glb") / "walk.glb"
    path.write_bytes(glb_bytes(load_clip("walk")))
    return path


def test_skeleton_skin_and_mesh(walk_glb):
    g = read(walk_glb)
    bones = list(RIG.bone_names)
    assert [n.name for n in g.nodes[:len(bones)]] == bones, "one node per Mecanim bone"
    skin = g.skins[0]
    assert skin.joints == list(range(len(bones))) and g.nodes[skin.skeleton].name == "Hips"
    ibm = accessor(g, skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    hips_rest = np.array(g.nodes[0].translation)
    np.testing.assert_allclose(hips_rest, [0, 0.975, 0], atol=1e-6), "Y up, metres"
    np.testing.assert_allclose(ibm[0][:3, 3], -hips_rest, atol=1e-6)
    mesh_node = next(n for n in g.nodes if n.mesh is not None)
    assert mesh_node.skin == 0 and mesh_node.translation is None and mesh_node.matrix is None
    prim = g.meshes[mesh_node.mesh].primitives[0]
    positions = accessor(g, prim.attributes.POSITION)
    joints = accessor(g, prim.attributes.JOINTS_0)
    assert len(positions) > 1000 and set(joints[:, 0]) == set(range(len(bones)))
    assert positions[:, 1].max() == pytest.approx(1.74, abs=0.01), "top of the head, Y up"
    left_hand = positions[joints[:, 0] == bones.index("LeftHand")]
    assert left_hand[:, 0].min() > 0.6, "the character's left is +X (it faces +Z)"


def test_animation_channels_and_timing(walk_glb):
    g, walk = read(walk_glb), load_clip("walk")
    anim = g.animations[0]
    assert anim.name == walk.name and len(g.animations) == 1
    paths = [(g.nodes[c.target.node].name, c.target.path) for c in anim.channels]
    assert paths[0] == ("Hips", "translation")
    assert sorted(p[0] for p in paths[1:]) == sorted(RIG.bone_names)
    assert {s.interpolation for s in anim.samplers} == {"LINEAR"}
    times = accessor(g, anim.samplers[0].input)[:, 0]
    np.testing.assert_allclose(np.diff(times), 1 / walk.fps, atol=1e-6)
    hips = accessor(g, anim.samplers[0].output)
    assert hips[-1, 2] - hips[0, 2] > 0.5, "the walk (rig +X) goes forward along glTF +Z"


def test_every_exported_file_kind_validates(walk_glb, exported, validator, tmp_path):
    multi = tmp_path / "clips.glb"  # several animations in one file
    multi.write_bytes(glb_bytes([load_clip(n) for n in ("stand", "crouch", "walk")]))
    one_frame = tmp_path / "pose.glb"
    pose = load_clip("crouch")
    one_frame.write_bytes(glb_bytes(type(pose)("pose", pose.rig, 30.0, pose.qpos[:1])))
    summary, _ = exported
    files = [walk_glb, multi, one_frame] + [p for e in summary.exported
                                            for k, p in e.files.items() if k.endswith(".glb")]
    reports = validator(files)
    assert len(reports) == len(files) >= 7
    for r in reports:
        assert r["issues"]["numErrors"] == 0 and r["issues"]["numWarnings"] == 0


@pytest.mark.parametrize("name", ["walk", "crouch"])
def test_round_trip_through_glb(tmp_path, name):
    clip = load_clip(name)
    path = tmp_path / f"{name}.glb"
    path.write_bytes(glb_bytes(clip))
    back = load_gltf_clip(path)
    assert back.fps == clip.fps and back.n_frames == clip.n_frames
    assert np.abs(back.qpos[:, 7:] - clip.qpos[:, 7:]).max() < 1e-4
    kin = Kinematics(RIG)
    err = max(np.abs(kin.body_pos(a) - kin.body_pos(b)).max() for a, b in zip(back.qpos, clip.qpos))
    assert err < 1e-4
