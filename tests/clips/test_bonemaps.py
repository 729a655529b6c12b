"""Built-in Unreal and Blender/Rigify maps and the topology fallback, on fixtures made from files
this project ships: the rig's own skeleton (a built-in clip exported as BVH) and the CMU walk,
with their joints renamed; and the CC0 RobotExpressive, mapped without a hand-written map."""

from __future__ import annotations

import re

import numpy as np
import pytest

from pipeline.clips import load_clip
from pipeline.clips.bonemaps import ROBOT_EXPRESSIVE, normalize_name
from pipeline.clips.bvh import load_bvh_clip
from pipeline.clips.gltf import load_gltf_clip
from pipeline.errors import BoneMapError
from pipeline.export.bvh import bvh_text
from pipeline.paths import project_root

EXAMPLES = project_root() / "examples" / "clips"
SIDES = ("Left", "Right")
PARTS = ("UpperArm", "LowerArm", "Hand", "UpperLeg", "LowerLeg", "Foot")

UNREAL = {"Hips": "pelvis", "Spine": "spine_03", "Head": "head",
          **{f"{s}{p}": f"{u}_{s[0].lower()}" for s in SIDES
             for p, u in zip(PARTS, ("upperarm", "lowerarm", "hand", "thigh", "calf", "foot"))}}
RIGIFY = {"Hips": "DEF-spine", "Spine": "DEF-spine.003", "Head": "DEF-spine.006",
          **{f"{s}{p}": f"DEF-{r}.{s[0]}" for s in SIDES
             for p, r in zip(PARTS, ("upper_arm", "forearm", "hand", "thigh", "shin", "foot"))}}
BLENDER = {"Hips": "Pelvis", "Spine": "Spine2", "Head": "Head",
           **{f"{s}{p}": f"{p}.{s[0]}" for s in SIDES for p in PARTS}}


def renamed(text: str, names: dict[str, str]) -> str:
    """A BVH text with its joints renamed (ROOT/JOINT lines)."""
    return re.sub(r"^(\s*(?:ROOT|JOINT) )(\S+)$", lambda m: m[1] + names.get(m[2], m[2]),
                  text, flags=re.MULTILINE)


def side_style(style: str) -> dict[str, str]:
    """The rig's bones under one of Blender's side spellings (thigh_L, L_thigh, ThighLeft...)."""
    out = {"Hips": "hips", "Spine": "chest", "Head": "head"}
    for s in SIDES:
        for p, part in zip(PARTS, ("upper_arm", "forearm", "hand", "thigh", "shin", "foot")):
            out[f"{s}{p}"] = style.format(p=part, s=s[0], S=s[0].lower(), side=s)
    return out


@pytest.fixture(scope="module")
def walk_bvh():
    return load_clip("walk"), bvh_text(load_clip("walk"))


def _load(tmp_path, text, **kw):
    path = tmp_path / "renamed.bvh"
    path.write_text(text)
    return load_bvh_clip(path, **kw)


@pytest.mark.parametrize("names,kind", [(UNREAL, "unreal"), (RIGIFY, "blender"),
                                        (BLENDER, "blender")], ids=["unreal", "rigify", "blender"])
def test_built_in_names_map_the_renamed_rig(tmp_path, walk_bvh, names, kind):
    walk, text = walk_bvh
    clip = _load(tmp_path, renamed(text, names))
    report = clip.notes["retarget"]
    assert report["map"] == kind and not report["unmapped"] and not report["guessed"]
    assert report["mapped"] == {bone: names[bone] for bone in report["mapped"]}
    np.testing.assert_allclose(clip.qpos, walk.qpos, atol=1e-6)


@pytest.mark.parametrize("style", ["{p}.{s}", "{p}_{s}", "{p}_{S}", "{s}_{p}", "{side}{p}",
                                   "{p}_{side}", "{S}.{p}"])
def test_every_blender_side_spelling(tmp_path, walk_bvh, style):
    clip = _load(tmp_path, renamed(walk_bvh[1], side_style(style)))
    assert clip.notes["retarget"]["map"] == "blender"
    assert not clip.notes["retarget"]["unmapped"]


def test_name_keys():
    assert normalize_name("DEF-thigh.L") == "thighl"
    assert normalize_name("Bip01 L Thigh") == "lthigh"
    assert normalize_name("ORG-upper_arm.R") == "upperarmr"


def test_topology_maps_the_rig_with_meaningless_names(tmp_path, walk_bvh):
    walk, text = walk_bvh
    rig_bones = list(UNREAL)
    anonymous = {b: f"bone{k:02d}" for k, b in enumerate(rig_bones)}
    clip = _load(tmp_path, renamed(text, anonymous))
    report = clip.notes["retarget"]
    assert report["map"] == "topology" and sorted(report["guessed"]) == sorted(rig_bones)
    assert report["mapped"] == anonymous, "every rig bone onto its own renamed joint"
    assert any("from the rest pose" in n for n in report["guess_notes"]), report["guess_notes"]
    np.testing.assert_allclose(clip.qpos, walk.qpos, atol=1e-6)


def test_topology_maps_the_cmu_walk_as_its_names_do(tmp_path):
    text = (EXAMPLES / "cmu_walk.bvh").read_text()
    joints = re.findall(r"^\s*(?:ROOT|JOINT) (\S+)$", text, flags=re.MULTILINE)
    anonymous = {j: f"j{k}" for k, j in enumerate(joints)}
    clip = _load(tmp_path, renamed(text, anonymous))
    named = load_clip(str(EXAMPLES / "cmu_walk.bvh"))
    expected = {b: anonymous[j] for b, j in named.notes["retarget"]["mapped"].items()}
    assert clip.notes["retarget"]["mapped"] == expected
    np.testing.assert_allclose(clip.qpos, named.qpos, atol=1e-9)


def test_robot_maps_without_a_hand_written_map():
    clip = load_gltf_clip(EXAMPLES / "RobotExpressive.glb", animation="Idle")
    report = clip.notes["retarget"]
    assert report["mapped"] == {rig: f for f, rig in ROBOT_EXPRESSIVE.items()}
    assert report["map"] == "blender+topology"
    assert set(report["guessed"]) == {"Hips", "Spine", "LeftHand", "RightHand"}
    assert "Hips: Body (the legs hang from it)" in report["guess_notes"]


def test_a_user_map_still_wins(tmp_path, walk_bvh):
    anonymous = {b: f"bone{k:02d}" for k, b in enumerate(UNREAL)}
    text = renamed(walk_bvh[1], anonymous)
    clip = _load(tmp_path, text, bone_map={"bone01": "Hips", "bone00": "Spine"})
    report = clip.notes["retarget"]
    assert report["mapped"]["Hips"] == "bone01" and report["mapped"]["Spine"] == "bone00"
    assert report["map"] == "user+topology" and "Hips" not in report["guessed"]


def test_a_skeleton_without_legs_names_what_the_hierarchy_lacks(tmp_path):
    text = """HIERARCHY
ROOT a
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT b
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 10 0
    }
  }
}
MOTION
Frames: 1
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0
"""
    with pytest.raises(BoneMapError, match=r"the hierarchy: found 0 pair\(s\) of limbs") as info:
        _load(tmp_path, text)
    assert info.value.field == "bone_map"



def _studio_rig():
    """The rig's rest skeleton grown into a studio rig (the names only for reading the test): a
    ground root and IK bones above the pelvis, three spine joints, neck, head with a head-top
    end and eyes, clavicles, twist bones, thigh and shin segments inside the chain, toes, and
    three three-joint fingers per hand. Returns (names, parents, rest positions (N, 3))."""
    from pipeline.clips.retarget import rig_skeleton

    sk = rig_skeleton("humanoid30")
    P = {n: sk.rest_pos[i] for i, n in enumerate(sk.names)}
    names, parents, pos = [], [], []

    def add(name, parent, p):
        names.append(name)
        parents.append(parent)
        pos.append(np.asarray(p, float))
        return len(names) - 1

    root = add("root", -1, [0, 0, 0])
    hips = add("pelvis", root, P["Hips"])
    ik = add("ik_foot_root", root, [0, 0, 0])
    add("ik_foot_l", ik, [0, 0.1, 0])
    add("ik_foot_r", ik, [0, -0.1, 0])
    s1 = add("spine_01", hips, P["Spine"])
    s2 = add("spine_02", s1, P["Spine"] + [0, 0, 0.15])
    chest = add("spine_03", s2, P["Spine"] + [0, 0, 0.3])
    neck = add("neck_01", chest, P["Head"] - [0, 0, 0.08])
    head = add("head", neck, P["Head"])
    add("head_end", head, P["Head"] + [0, 0, 0.2])
    for side, y in (("l", 0.03), ("r", -0.03)):
        add(f"eye_{side}", head, P["Head"] + [0.1, y, 0.1])
    for side, s in (("Left", "l"), ("Right", "r")):
        sg = 1 if side == "Left" else -1
        ua_p, fa_p, hd_p = (P[f"{side}{b}"] for b in ("UpperArm", "LowerArm", "Hand"))
        cl = add(f"clavicle_{s}", chest, P["Spine"] + [0, sg * 0.05, 0.33])
        ua = add(f"upperarm_{s}", cl, ua_p)
        add(f"upperarm_twist_{s}", ua, (ua_p + fa_p) / 2)
        fa = add(f"lowerarm_{s}", ua, fa_p)
        add(f"lowerarm_twist_{s}", fa, (fa_p + hd_p) / 2)
        hd = add(f"hand_{s}", fa, hd_p)
        for k, dz in enumerate((-0.02, 0.0, 0.02)):
            j = hd
            for n, dy in enumerate((0.08, 0.12, 0.15), 1):
                j = add(f"finger{k}{n}_{s}", j, hd_p + [0, sg * dy, dz])
        th_p, sh_p, ft_p = (P[f"{side}{b}"] for b in ("UpperLeg", "LowerLeg", "Foot"))
        th = add(f"thigh_{s}", hips, th_p)
        seg = add(f"thigh_seg_{s}", th, (th_p + sh_p) / 2)
        sh = add(f"calf_{s}", seg, sh_p)
        seg = add(f"calf_seg_{s}", sh, (sh_p + ft_p) / 2)
        ft = add(f"foot_{s}", seg, ft_p)
        add(f"ball_{s}", ft, ft_p + [0.15, 0, -0.05])
    return names, parents, np.array(pos)


def test_topology_finds_the_limbs_among_a_studio_rigs_extra_bones():
    from pipeline.clips.topology_map import guess_humanoid

    names, parents, pos = _studio_rig()
    guess = guess_humanoid([f"j{i}" for i in range(len(names))], parents, pos)
    found = {bone: names[int(j[1:])] for bone, j in guess.rig_to_source.items()}
    assert found == {**UNREAL, "Spine": "spine_03", "Head": "head"}
    assert not guess.problems
