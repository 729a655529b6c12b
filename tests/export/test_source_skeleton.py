"""``[export] skeleton = "source"``: transitions written on the character's own skeleton.

Real runs (12 samples, in this process) of RobotExpressive's own states (Idle, Sitting on its
seat, Running, Walking; the transitions Idle -> Sitting, Idle -> Running and Sitting -> Idle)
and of the CMU walk (0.5 s -> 2.0 s), exported on the rig and on the source; the files are
read back with this project's importers, the Khronos validator, three.js and
``bvhio``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.clips.bvh import load_bvh_clip, read_bvh
from pipeline.clips.gltf import load_gltf_clip
from pipeline.errors import ManifestError
from pipeline.export import export_run
from pipeline.export.file_skeleton import file_skeleton
from pipeline.export.source_check import angles

from .conftest import DATA

ROBOT, CMU = DATA / "RobotExpressive.glb", DATA / "cmu_walk.bvh"
MANIFEST = """
name = "{name}"
seed = 3
[defaults]
samples = 12
random_samples = 4
batch_size = 6
control_points = 5
[export]
skeleton = "source"
"""
ROBOT_STATES = f"""
[states.idle]
clip = "{ROBOT}#Idle"
at = 1.0
[states.sit]
clip = "{ROBOT}#Sitting"
at = 0.4
[[states.sit.boxes]]  # the seat the file does not carry (manifests/robot-graph.toml)
pos = [-0.35, -0.004, 0.255]
size = [0.2, 0.2, 0.255]
[states.run]
clip = "{ROBOT}#Running"
at = 0.3
[states.walk]
clip = "{ROBOT}#Walking"
at = 0.2
[[transitions]]
from = "idle"
to = "sit"
[[transitions]]
from = "idle"
to = "run"
[[transitions]]
from = "sit"
to = "idle"
"""
CMU_STATES = f"""
[states.a]
clip = "{CMU}"
at = 0.5
[states.b]
clip = "{CMU}"
at = 2.0
[[transitions]]
from = "a"
to = "b"
"""


def _run(tmp_path_factory, build_run_dir, name: str, states: str):
    root = tmp_path_factory.mktemp(name)
    (root / "m.toml").write_text(MANIFEST.format(name=name) + states)
    return build_run_dir(root / "m.toml", root / "run")


def _exported_twice(run, names: list[str], fmt: str):
    """The transitions exported on the rig (read back, by name), then on the source (the
    manifest's)."""
    load = load_gltf_clip if fmt == "glb" else load_bvh_clip
    export_run(run, skeleton="rig")
    on_rig = {name: load(run / "clips" / name / f"transition.{fmt}") for name in names}
    summary = export_run(run)
    return on_rig, summary


@pytest.fixture(scope="module")
def robot_run(tmp_path_factory, build_run_dir):
    run = _run(tmp_path_factory, build_run_dir, "robot", ROBOT_STATES)
    on_rig, summary = _exported_twice(run, ["idle-sit", "idle-run", "sit-idle"], "glb")
    assert sorted(e.transition for e in summary.exported) == ["idle-run", "idle-sit", "sit-idle"], \
        summary.skipped
    return run, on_rig


@pytest.fixture(scope="module")
def cmu_run(tmp_path_factory, build_run_dir):
    run = _run(tmp_path_factory, build_run_dir, "cmu", CMU_STATES)
    on_rig, summary = _exported_twice(run, ["a-b"], "bvh")
    assert [e.transition for e in summary.exported] == ["a-b"], summary.skipped
    return run, on_rig["a-b"]


def _beyond(ref: str, times: np.ndarray) -> np.ndarray:
    """(T, J) what the rig angles of a state file's own pose at clip ``times`` (solved by the
    importer's steps without the rig's limits: ``rig_angles``) add to its clip's there."""
    from pipeline.clips import load_clip
    from pipeline.export.source_skeleton import rig_angles, source_frame

    path, _, anim = ref.partition("#")
    kept = load_clip(ref)
    offset = 1 / kept.notes["source"]["fps"] if kept.notes["retarget"]["dropped_first_frame"] \
        else 0.0
    frame = source_frame(path, anim or None, kept.rig)
    t = np.clip(times, 0.0, kept.duration)
    angles = rig_angles(frame, frame.skel.local_pose(anim or None, t + offset))
    return angles - np.array([kept.sample(float(x))[7:] for x in t])


@pytest.mark.parametrize("ref,atol", [(f"{ROBOT}#Running", 1e-12), (str(CMU), 1e-9)])
def test_rig_angles_are_the_import_without_limits(ref, atol):
    """At the file's own frames, ``rig_angles`` is the import without the rig's limits, which
    differs from the import with them on the joints the limits clamp."""
    from pipeline.clips import load_clip

    kept, free = load_clip(ref), load_clip(ref, limits=False)
    assert np.abs(free.qpos - kept.qpos)[:, :7].max() == 0.0
    np.testing.assert_allclose(kept.qpos[:, 7:] + _beyond(ref, kept.times), free.qpos[:, 7:],
                               atol=atol)
    from pipeline.clips.retarget import rig_skeleton

    moved = np.abs(free.qpos - kept.qpos).max(axis=0)[7:] > 1e-9
    joints = rig_skeleton(kept.rig).rig.joint_names
    assert set(kept.notes["retarget"]["clamped"]) <= {j for j, m in zip(joints, moved) if m}


def _round_trip(run, name: str, on_rig, clamped: set[str]) -> None:
    """Import -> export on the source skeleton -> import again (``source_check.round_trip``):
    within 1e-3 rad of the rig clip plus what the export carries in the rig's angles on every
    mapped joint without the rig's limits, and with them on every bone the file keeps within
    the limits (``clamped``: the others)."""
    from pipeline.export.source_check import round_trip

    back = round_trip(run, name, on_rig)
    assert back.free < 1e-3 and back.kept < 1e-3, back
    assert set(back.clamped) == clamped, back


def test_round_trip_on_the_robot(robot_run):
    run, on_rig = robot_run
    back = load_gltf_clip(run / "clips" / "idle-sit" / "transition.glb")
    from pipeline.clips.bonemaps import ROBOT_EXPRESSIVE

    assert back.notes["retarget"]["mapped"] == {r: f for f, r in ROBOT_EXPRESSIVE.items()}
    # Idle and Sitting twist the right hand 6.6 degrees past the rig's limit
    assert set(back.notes["retarget"]["clamped"]) <= {"RightHand_twist"}
    _round_trip(run, "idle-sit", on_rig["idle-sit"], {"RightHand"})


def test_round_trip_into_the_robots_run(robot_run):
    """Running at 0.3 s swings the arms past the rig's limits (17.6 degrees at most)."""
    run, on_rig = robot_run
    assert np.degrees(np.abs(_beyond(f"{ROBOT}#Running", np.array([0.3]))).max()) > 5
    _round_trip(run, "idle-run", on_rig["idle-run"],
                {"LeftUpperArm", "LeftLowerArm", "LeftHand", "RightHand"})


def test_robot_seams_are_the_files_own_poses(robot_run):
    """Every joint, mapped or not: the first frame is Idle at 1.0 s, the last Sitting at 0.4 s
    (the places of the hips and of the feet, which hang from the root, aside: the simulation
    decides them), so neither seam jumps more than a crossfade (which starts and ends on those
    poses)."""
    run, _ = robot_run
    skel = file_skeleton(run / "clips" / "idle-sit" / "transition.glb")
    pose = skel.local_pose(None, np.array([0.0, 100.0]))  # the first and the last frame
    robot = file_skeleton(ROBOT)
    fps = 30.0
    idle = robot.local_pose("Idle", np.array([1.0 - 1 / fps, 1.0]))
    sit = robot.local_pose("Sitting", np.array([0.4, 0.4 + 1 / fps]))
    jump_in, fade_in = angles(pose.rot[0], idle.rot[1]), angles(idle.rot[0], idle.rot[1])
    jump_out, fade_out = angles(pose.rot[-1], sit.rot[0]), angles(sit.rot[0], sit.rot[1])
    assert jump_in.max() < 1e-5 and jump_out.max() < 1e-5
    assert (angles(idle.rot[0], pose.rot[0]).max() <= fade_in.max() + 1e-5
            and angles(pose.rot[-1], sit.rot[1]).max() <= fade_out.max() + 1e-5)
    placed = [skel.names.index(n) for n in ("Body", "FootL", "FootR")]  # hips; IK-style feet
    moved = np.abs(pose.pos[-1] - sit.pos[0]).max(axis=1)
    assert np.all(np.delete(moved, placed) < 1e-5), "only hips and feet placed by the simulation"


@pytest.mark.parametrize("fixture,names", [("robot_run", ["idle-sit", "idle-run", "sit-idle"]),
                                           ("cmu_run", ["a-b"])])
def test_no_seam_jumps_more_than_the_crossfade(request, fixture, names):
    """In each preview on the character (the source animation, the transition, the target
    animation), the largest per-joint angle jump at either seam, over all the file's joints,
    is the crossfade's: the animation's own one-frame turn there."""
    from pipeline.export.source_check import seam_jumps

    run = request.getfixturevalue(fixture)[0]
    for name in names:
        jumps = seam_jumps(run, name)
        assert jumps.ok, (name, jumps)
        assert jumps.seam_in == pytest.approx(jumps.crossfade_in, abs=1e-5), (name, jumps)
        # None: the preview has no frame after Sitting at 0.4 s, the end of its animation
        assert jumps.seam_out == pytest.approx(jumps.crossfade_out, abs=1e-5), (name, jumps)
        assert (jumps.seam_out is None) == name.endswith("-sit"), (name, jumps)


def test_a_composite_meets_the_still_states_own_pose_where_it_passes_it():
    """A composite through a still state (walk -> idle -> sit, 10 frames passing Idle at
    frame 3) is two legs on the character: into Idle's own pose (w = 1) at the shared frame,
    then out of it, running on from its time."""
    from pipeline.export.on_source import leg_poses, legs_of, state_frame
    from pipeline.motion.spec import ClipState

    walk, idle, sit = (ClipState(f"{ROBOT}#{a}", t) for a, t in
                       (("Walking", 0.5), ("Idle", 1.0), ("Sitting", 0.4)))
    legs = legs_of(walk, sit, 10, {"clip": idle.clip, "at": idle.at, "bone_map": [],
                                   "frame": 3})
    assert [(g.source, g.target, g.frames) for g in legs] == [(walk, idle, 4), (idle, sit, 7)]
    frame = state_frame(walk, "humanoid30")
    src, tgt, w = leg_poses(frame, "humanoid30", legs, 30.0)
    assert src.qpos.shape[0] == tgt.qpos.shape[0] == len(w) == 10
    own = file_skeleton(ROBOT).local_pose("Idle", np.array([1.0, 1.0 + 1 / 30]))
    assert w[0] == 0.0 and w[3] == 1.0 and 0.0 < w[4] < 0.1 and w[-1] == 1.0
    assert angles(tgt.local.rot[3], own.rot[0]).max() < 1e-12
    assert angles(src.local.rot[4], own.rot[1]).max() < 1e-12


def test_robot_library_carries_the_robot(robot_run, validator, three_loader):
    run, _ = robot_run
    clips = run / "clips"
    files = [clips / "library.glb", clips / "idle-sit" / "transition.glb",
             clips / "idle-sit" / "preview.glb"]
    for report in validator(files):
        assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0
    (lib, single, _) = three_loader(files)
    assert lib["skinned_meshes"] == 4 and {"Torso_1", "Palm2L", "Middle2L"} <= set(lib["bones"])
    names = [a["name"] for a in lib["animations"]]
    assert names[:4] == ["state:idle", "state:sit", "state:run", "state:walk"]
    assert sorted(names[4:]) == ["idle->run", "idle->sit", "sit->idle"]
    assert all(a["unbound"] == 0 and a["valid"] for a in lib["animations"] + single["animations"])
    graph = json.loads((clips / "graph.json").read_text())
    assert graph["skeleton"] == {"kind": "source", "file": "RobotExpressive.glb"}
    meta = json.loads((clips / "idle-sit" / "transition.json").read_text())
    assert meta["skeleton"]["kind"] == "source" and meta["skeleton"]["joints"] == 43
    assert meta["skeleton"]["formats"] == ["glb"]


def test_cmu_transition_is_bvh_on_the_cmu_hierarchy(cmu_run):
    run, on_rig = cmu_run
    path = run / "clips" / "a-b" / "transition.bvh"
    mine, theirs = read_bvh(path), read_bvh(CMU)
    assert [(j.name, j.parent, j.offset, j.channels, j.end_site) for j in mine.joints] == \
        [(j.name, j.parent, j.offset, j.channels, j.end_site) for j in theirs.joints]
    _round_trip(run, "a-b", on_rig, {"LeftUpperArm", "LeftLowerArm", "LeftHand",
                                     "RightUpperArm", "RightLowerArm", "RightHand"})


def test_cmu_transition_reads_in_bvhio(cmu_run):
    bvhio = pytest.importorskip("bvhio", reason="bvhio (a test dependency) is not installed")
    run, _ = cmu_run
    path = run / "clips" / "a-b" / "transition.bvh"
    theirs = bvhio.readAsBvh(str(CMU))
    mine = bvhio.readAsBvh(str(path))

    def joints(bvh):
        out = []

        def walk(j):
            out.append((j.Name, tuple(j.Channels)))
            for c in j.Children:
                walk(c)
        walk(bvh.Root)
        return out

    assert joints(mine) == joints(theirs)
    assert mine.FrameCount == read_bvh(path).frames.shape[0]
    assert mine.FrameTime == pytest.approx(1 / 30)


MIXED = f"""
[states.idle]
clip = "{ROBOT}#Idle"
at = 1.0
[states.walk]
clip = "{CMU}"
at = 0.5
[[transitions]]
from = "idle"
to = "walk"
"""


@pytest.mark.parametrize("states,match", [
    (MIXED, r"state 'walk' comes from .*cmu_walk.bvh, whose skeleton is not the one of state "
            r"'idle' .*valid choices: skeleton = \"rig\""),
    (MIXED.replace(f'"{CMU}"', '"stand"'), r"state 'walk' takes the built-in .*'stand'"),
])
def test_states_on_two_skeletons_are_refused_before_any_run(tmp_path, states, match):
    from pipeline.manifest import load_manifest

    path = tmp_path / "m.toml"
    path.write_text(MANIFEST.format(name="mixed") + states)
    with pytest.raises(ManifestError, match=match) as info:
        load_manifest(path)
    assert info.value.field == "export.skeleton" and info.value.source == str(path)
    path.write_text(MANIFEST.format(name="mixed").replace('"source"', '"cartoon"') + states)
    with pytest.raises(ManifestError, match="expected 'rig' or 'source', got 'cartoon'"):
        load_manifest(path)


def test_export_on_the_source_of_a_mixed_run_writes_nothing(tmp_path, build_run_dir):
    from pipeline.errors import ConfigError

    (tmp_path / "m.toml").write_text(MANIFEST.format(name="mixed").replace(
        'skeleton = "source"', 'skeleton = "rig"') + MIXED)
    run = build_run_dir(tmp_path / "m.toml", tmp_path / "run")
    with pytest.raises(ConfigError, match="state 'walk' comes from") as info:
        export_run(run, skeleton="source")
    assert info.value.field == "export.skeleton"
    assert not (run / "clips").exists(), "nothing written"


def test_clip_info_preview_on_the_rig_and_on_the_robot(tmp_path, capsys, validator):
    from pipeline.cli import main

    out = tmp_path / "check.glb"
    assert main(["clip-info", f"{ROBOT}#Walking", "--no-tree", "--preview", str(out)]) == 0
    assert f"preview     {out} (on the rig), {tmp_path / 'check.source.glb'}" in \
        capsys.readouterr().out
    for report in validator([out, tmp_path / "check.source.glb"]):
        assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0
    imported = load_gltf_clip(ROBOT, animation="Walking")
    on_rig = load_gltf_clip(out)
    on_robot = load_gltf_clip(tmp_path / "check.source.glb")
    np.testing.assert_allclose(on_rig.qpos[:, 7:], imported.qpos[:, 7:], atol=1e-4)
    # no residual in a preview: the robot shows exactly what the rig carries
    np.testing.assert_allclose(on_robot.qpos[:, 7:], imported.qpos[:, 7:], atol=1e-4)


def test_clip_info_preview_of_the_cmu_walk_is_bvh_on_its_hierarchy(tmp_path, capsys):
    from pipeline.cli import main

    out = tmp_path / "walk.glb"
    assert main(["clip-info", str(CMU), "--no-tree", "--preview", str(out)]) == 0
    source = tmp_path / "walk.source.bvh"
    assert [j.name for j in read_bvh(source).joints] == [j.name for j in read_bvh(CMU).joints]
    np.testing.assert_allclose(load_bvh_clip(source).qpos[:, 7:],
                               load_bvh_clip(CMU).qpos[:, 7:], atol=1e-4)


def test_variants_are_written_on_the_robot(tmp_path, build_run_dir, validator):
    from pipeline.export.variants import export_variants

    # the rig's own strength: the physics this test's 12 samples were chosen on
    states = ROBOT_STATES.split("[[transitions]]")[0] + """[[transitions]]
from = "idle"
to = "sit"
strength = 1.0
[[schedules]]
name = "jerk"
vary = "sigma.J"
values = [300, 200]
samplers = ["sequential"]
"""
    (tmp_path / "m.toml").write_text(MANIFEST.format(name="variants") + states)
    run = build_run_dir(tmp_path / "m.toml", tmp_path / "run")
    summary = export_variants(run)
    assert [v.name for v in summary.exported] == ["sigma.J=300", "sigma.J=200"], summary.skipped
    files = [v.files["variant.glb"] for v in summary.exported]
    for path in files:
        assert file_skeleton(path).names == file_skeleton(ROBOT).names
        meta = json.loads(path.with_suffix(".json").read_text())
        assert meta["skeleton"]["kind"] == "source"
    for report in validator(files):
        assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0
