"""``export_run`` and the ``export`` / ``clip-info`` commands on a small in-process run."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import pipeline
from pipeline.cli import main
from pipeline.clips import Kinematics, heading_of, load_clip
from pipeline.clips.bvh import load_bvh_clip
from pipeline.clips.gltf import load_gltf_clip
from pipeline.export import export_run
from pipeline.export.preview import clamp_to_limits
from pipeline.jobs import spec_from_json
from pipeline.motion import build_problem
from pipeline.clipend.clip import clip_of_rollout
from pipeline.rig import load_rig
from pipeline.store import load_runs

from .conftest import DATA

RIG = load_rig("humanoid30")
FILES = {"transition.glb", "transition.bvh", "preview.glb", "preview.bvh", "transition.json"}


def test_writes_every_transition(exported, run_dir):
    summary, calls = exported
    assert [e.transition for e in summary.exported] == ["stand-crouch", "turn"]
    # one call as each transition is written, in the order they finish
    assert [c[:2] for c in calls] == [(1, 2), (2, 2)]
    assert sorted(c[2] for c in calls) == ["stand-crouch", "turn"]
    for e in summary.exported:
        assert e.folder == run_dir / "clips" / e.transition
        assert set(e.files) == FILES and all(p.is_file() for p in e.files.values())


def test_the_files_do_not_depend_on_the_number_of_workers(exported, run_dir, tmp_path):
    """The default export runs the transitions in worker processes (one per core); in this
    process alone it writes the same bytes."""
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy, ignore=shutil.ignore_patterns("clips"))
    alone = export_run(copy, workers=1)
    assert [e.transition for e in alone.exported] == [e.transition for e in exported[0].exported]
    for e in exported[0].exported:
        for kind, path in e.files.items():
            assert (copy / "clips" / e.transition / kind).read_bytes() == path.read_bytes(), \
                (e.transition, kind)
    assert (copy / "clips" / "graph.json").read_bytes() == \
        (run_dir / "clips" / "graph.json").read_bytes()


@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_a_bad_number_of_workers_is_refused(run_dir, workers):
    from pipeline.errors import ConfigError

    with pytest.raises(ConfigError, match="--workers"):
        export_run(run_dir, workers=workers)


def test_sidecar(exported, run_dir):
    runs = load_runs(run_dir).set_index("transition")
    meta = json.loads((run_dir / "clips" / "turn" / "transition.json").read_text())
    row = runs.loc["turn"]
    assert meta["package_version"] == pipeline.__version__
    assert meta["source"] == {"state": "stand", "clip": "stand", "leave_time": 1.0}
    assert meta["target"] == {"state": "crouch", "clip": "crouch", "enter_time": 0.5}
    assert meta["status"] == "ok"
    assert meta["heading_deg"] == 45.0 and meta["root_offset"] == {"forward": 0.2, "left": 0.1}
    assert meta["fitness"] == pytest.approx(row.best_fitness)
    assert meta["fitness_replayed"] == pytest.approx(row.best_fitness, rel=1e-9)
    assert set(meta["goal_parts"]) == {"f_E", "mu_P", "mu_R", "mu_V", "mu_J", "mu_D", "i_max",
                                       "t_max"}
    assert meta["sampler"] == row.sampler and meta["seed"] == row.seed
    assert meta["run_id"] == row.run_id
    assert meta["clip"]["fps"] == 30.0 and meta["frames"]["bvh_units_per_metre"] == 100.0
    assert set(meta["files"]) == FILES - {"transition.json"}


def problem_and_clip(run_dir, transition):
    row = load_runs(run_dir).set_index("transition").loc[transition]
    problem = build_problem(spec_from_json(row.spec_json))
    x = np.load(run_dir / row.best_path)
    rollout = problem.simulate(x[None])[0]
    result = problem.score(rollout)
    # at the cut the export chose (pipeline.export.cut), which its sidecar records
    cut = json.loads((run_dir / "clips" / transition / "transition.json").read_text())["cut"]
    assert cut["mode"] == "search" and cut["fitness_i_max"] == result.i_max
    result = dataclasses.replace(result, i_max=cut["i_max"],
                                 t_max=float(rollout.times[cut["i_max"]]))
    return problem, clamp_to_limits(clip_of_rollout(problem, rollout, result, fps=30.0))[0]


@pytest.mark.parametrize("transition", ["stand-crouch", "turn"])
def test_exported_transition_round_trips_and_ends_on_the_goal(exported, run_dir, transition):
    problem, clip = problem_and_clip(run_dir, transition)
    folder = run_dir / "clips" / transition
    kin = Kinematics(RIG)
    for back in (load_gltf_clip(folder / "transition.glb"),
                 load_bvh_clip(folder / "transition.bvh")):
        assert back.n_frames == clip.n_frames and back.fps == 30.0
        assert np.abs(back.qpos[:, 7:] - clip.qpos[:, 7:]).max() < 1e-4
        err = max(np.abs(kin.body_pos(a) - kin.body_pos(b)).max()
                  for a, b in zip(back.qpos, clip.qpos))
        assert err < 1e-4
        # the goal pose, height and heading, at the ground position reached ("achieved" anchor)
        goal = problem.goal.state.qpos
        np.testing.assert_allclose(back.qpos[-1, 2], goal[2], atol=1e-4)
        np.testing.assert_allclose(back.qpos[-1, 7:], goal[7:], atol=1e-4)
        assert heading_of(back.qpos[-1]) == pytest.approx(heading_of(goal), abs=1e-4)


def test_preview_is_source_tail_transition_target_head(exported, run_dir):
    problem, clip = problem_and_clip(run_dir, "turn")
    preview = load_bvh_clip(run_dir / "clips" / "turn" / "preview.bvh")
    meta = json.loads((run_dir / "clips" / "turn" / "transition.json").read_text())
    seg = meta["preview"]
    assert seg["source_tail_s"] == pytest.approx(1.0) and seg["target_head_s"] == pytest.approx(1.0)
    n_tail = round(seg["source_tail_s"] * 30)
    assert preview.n_frames == n_tail + clip.n_frames + round(seg["target_head_s"] * 30)
    middle = preview.qpos[n_tail:n_tail + clip.n_frames]
    np.testing.assert_allclose(middle[:, 7:], clip.qpos[:, 7:], atol=1e-4)
    join = n_tail + clip.n_frames
    step = np.abs(preview.qpos[join, :3] - preview.qpos[join - 1, :3]).max()
    assert step < 0.05, "no jump where the target head joins (placed by the goal transform)"
    assert np.abs(np.diff(preview.qpos[join:, :3], axis=0)).max() < 0.05


def test_export_command(exported, run_dir, capsys):
    assert main(["export", str(run_dir), "--format", "bvh", "--fps", "24"]) == 0
    out = capsys.readouterr().out
    assert "stand-crouch: fitness" in out and "turn" in out
    meta = json.loads((run_dir / "clips" / "stand-crouch" / "transition.json").read_text())
    assert meta["clip"]["fps"] == 24.0
    assert main(["export", str(run_dir)]) == 0  # back to the session's files


def test_export_command_errors(tmp_path, capsys):
    assert main(["export", str(tmp_path)]) == 2
    assert "not a run directory" in capsys.readouterr().err


def test_export_command_validates(exported, run_dir, validator, capsys):
    assert main(["export", str(run_dir), "--validate"]) == 0
    assert "0 errors, 0 warnings" in capsys.readouterr().out


def test_clip_info_command(capsys):
    assert main(["clip-info", str(DATA / "cmu_walk.bvh")]) == 0
    out = capsys.readouterr().out
    for text in ("31 joints, 7 end sites", "120 Hz", "15/15 rig bones (cmu map)",
                 "LeftUpperLeg   <- LeftUpLeg", "LeftUpperArm_updown", "first frame dropped"):
        assert text in out
    robot = str(DATA / "RobotExpressive.glb")
    assert main(["clip-info", robot + "#Idle", "--no-tree"]) == 0  # mapped without a bone map
    out = capsys.readouterr().out
    assert "[Idle]" in out and "(blender+topology map), found from the built-in blender" in out
    assert "guessed: Hips: Body (the legs hang from it)" in out
    assert main(["clip-info", robot + "#Idle", "--bone-map", "robot-expressive", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["retarget"]["coverage"] == "15/15 rig bones" and info["fps"] == 24.0
    assert main(["clip-info", robot + "#Nope"]) == 2
    assert "the file's animations: Dance" in capsys.readouterr().err


def test_a_transition_whose_clip_file_vanished_is_skipped(tmp_path, capsys, build_run_dir):
    from pipeline.export.bvh import write_bvh
    from pipeline.clips import load_clip

    write_bvh(load_clip("crouch"), tmp_path / "crouch.bvh")
    (tmp_path / "m.toml").write_text("""
name = "vanish"
[defaults]
samples = 4
random_samples = 1
batch_size = 4
control_points = 5
[states.stand]
clip = "stand"
at = 1.0
[states.low]
clip = "crouch.bvh"
[[transitions]]
from = "stand"
to = "low"
""")
    run_dir = build_run_dir(tmp_path / "m.toml", tmp_path / "run")
    (tmp_path / "crouch.bvh").unlink()
    summary = export_run(run_dir)
    assert not summary.exported
    [(name, reason)] = summary.skipped
    assert name == "stand-low" and "crouch.bvh" in reason and "not found" in reason
    assert main(["export", str(run_dir)]) == 1
    assert "skipped stand-low" in capsys.readouterr().out


def test_metrics_of_the_exported_clip_equal_the_reports(exported, run_dir):
    from pipeline.clips import load_clip
    from pipeline.quality.kinematics import ClipKinematics
    from pipeline.quality.selfcontact import self_contact
    from reports.transitions import best_runs, build_motion, measure

    row = best_runs(load_runs(run_dir), {}, run_dir)["stand-crouch"]
    motion = build_motion(run_dir, row)
    assert motion.end == "planted"  # the manifest's default
    spec = spec_from_json(row["spec_json"])
    src = load_clip(spec.source.clip, rig=spec.rig).sample(spec.source.at)
    seams = ClipKinematics.of(RIG, np.array([motion.before[-1], src, motion.after[0],
                                             motion.after[1], motion.physics[-1]])).body_pos
    # the exported file, read back, measures as the report's physics clip (up to the BVH
    # text's rounding, which a one-frame velocity difference multiplies by 30)
    back = load_bvh_clip(run_dir / "clips" / "stand-crouch" / "transition.bvh")
    assert back.n_frames == len(motion.physics)
    got = measure(ClipKinematics.of(RIG, back.qpos), 30.0, seams[4], seams[0:2], seams[2:4],
                  self_contact(RIG, back.qpos).depth)
    for name, value in motion.metrics["physics"].as_dict().items():
        assert getattr(got, name) == pytest.approx(value, rel=2e-3, abs=1e-3, nan_ok=True), name


def test_a_transition_with_no_transition_ships_the_inertialized_crossfade(tmp_path, capsys,
                                                                        build_run_dir):
    """8 samples (K = 2) on stand -> crouch one footstep ahead find nothing above the hard cut:
    the export ships the inertialized crossfade in its place (stale files of an earlier export
    replaced), marked as such, from the source's pose at the leave time to the goal pose."""
    (tmp_path / "m.toml").write_text("""
name = "none"
[defaults]
samples = 8
random_samples = 2
batch_size = 8
control_points = 2
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[[transitions]]
from = "stand"
to = "crouch"
footsteps = 1
""")
    run_dir = build_run_dir(tmp_path / "m.toml", tmp_path / "run")
    row = load_runs(run_dir).iloc[0]
    assert row.status == "no_transition" and "hard cut" in row.reason
    folder = run_dir / "clips" / "stand-crouch"
    folder.mkdir(parents=True)
    (folder / "transition.glb").write_bytes(b"stale")
    summary = export_run(run_dir)
    assert not summary.skipped and not summary.failed
    assert summary.no_transition == ["stand-crouch"]
    [item] = summary.exported
    assert item.shipped == "crossfade"
    assert sorted(p.name for p in folder.iterdir()) == [
        "preview.bvh", "preview.glb", "transition.bvh", "transition.glb", "transition.json"]
    meta = json.loads((folder / "transition.json").read_text())
    assert meta["status"] == "no_transition" and meta["reason"] == row.reason
    assert (meta["verdict"], meta["shipped"]) == ("no transition", "crossfade")
    assert meta["clip"]["end"] == "crossfade (inertialized)" and meta["checks"] == []
    assert meta["run_id"] == row.run_id
    assert meta["goal_parts"]["t_max"] == pytest.approx(row.best_t_max)
    blend, cross = meta["metrics"]["blend"], meta["metrics"]["crossfade"]
    assert blend["end_pose_error"] == pytest.approx(0.0, abs=1e-6)
    # inertialized: no velocity jump into the clip, unlike the linear crossfade's weight ramp
    assert blend["seam_in"] < cross["seam_in"]
    clip = load_gltf_clip(folder / "transition.glb")
    spec = spec_from_json(row.spec_json)
    goal = build_problem(spec).goal.state.qpos
    kin = Kinematics(RIG)
    source = kin.body_pos(load_clip(spec.source.clip, rig=spec.rig).sample(spec.source.at))
    target = load_clip(spec.target.clip, rig=spec.rig).sample(spec.target.at)
    assert clip.n_frames == 16  # 0.5 s at 30 fps
    assert np.allclose(kin.body_pos(clip.qpos[0]), source, atol=1e-3)
    assert np.allclose(clip.qpos[-1][7:], target[7:], atol=1e-4)
    assert np.allclose(clip.qpos[-1][:2], goal[:2], atol=1e-4)
    graph = json.loads((run_dir / "clips" / "graph.json").read_text())
    [t] = graph["transitions"]
    assert (t["name"], t["shipped"], t["status"]) == ("stand-crouch", "crossfade", "no_transition")
    assert graph["missing"] == []
    assert main(["export", str(run_dir)]) == 0
