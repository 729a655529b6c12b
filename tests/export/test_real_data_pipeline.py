"""End to end on the real test data: `run` (embedded Ray, tiny budget) for transitions between
states taken from RobotExpressive (Idle -> Sitting, via a user bone map in the manifest) and
the CMU walk (-> the built-in crouch); `run` exports at the end; the GLBs validate and the
BVHs read back. The walk moves, so CMU -> crouch runs with the moving defaults
(pipeline.defaults); Idle -> Sitting at 0.4 s (settled on its seat) is still; a transition
that ends ``no_transition`` ships the inertialized crossfade, marked as such."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.clips.bonemaps import ROBOT_EXPRESSIVE
from pipeline.clips.bvh import load_bvh_clip

from .conftest import DATA


def manifest_text() -> str:
    robot = (DATA / "RobotExpressive.glb").resolve()
    walk = (DATA / "cmu_walk.bvh").resolve()
    bone_map = ", ".join(f'{k} = "{v}"' for k, v in ROBOT_EXPRESSIVE.items())
    return f"""
name = "real-data"
seed = 11
[defaults]
samples = 8
random_samples = 2
batch_size = 8
control_points = 2
[states.robot_idle]
clip = "{robot}#Idle"
at = 1.0
bone_map = {{ {bone_map} }}
[states.robot_sit]
clip = "{robot}#Sitting"
at = 0.4
bone_map = "robot-expressive"
[states.cmu_walk]
clip = "{walk}"
at = 1.0
[states.crouch]
clip = "crouch"
[[transitions]]
from = "robot_idle"
to = "robot_sit"
[[transitions]]
from = "cmu_walk"
to = "crouch"
"""


@pytest.fixture(scope="module")
def real_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("real")
    (root / "real.toml").write_text(manifest_text())
    out = root / "run"
    code = main(["run", str(root / "real.toml"), "--out", str(out), "--workers", "2",
                 "--no-report"])
    assert code == 0
    return out


TRANSITIONS = ["robot_idle-robot_sit", "cmu_walk-crouch"]


def exported(run_dir) -> list[str]:
    from pipeline.store import load_runs

    runs = load_runs(run_dir).set_index("transition")
    return [n for n in TRANSITIONS if runs.loc[n, "status"] == "ok"]


def test_a_named_example_bone_map_is_the_full_table(real_run):
    resolved = tomllib.loads((real_run / "manifest.resolved.toml").read_text())["states"]
    assert resolved["robot_sit"]["bone_map"] == resolved["robot_idle"]["bone_map"] \
        == ROBOT_EXPRESSIVE


def test_run_exports_every_transition(real_run):
    assert "robot_idle-robot_sit" in exported(real_run)
    for name in exported(real_run):
        folder = real_run / "clips" / name
        meta = json.loads((folder / "transition.json").read_text())
        assert meta["transition"] == name and meta["fitness"] is not None
        for kind in ("transition", "preview"):
            clip = load_bvh_clip(folder / f"{kind}.bvh")
            assert clip.notes["retarget"]["same_skeleton"] and clip.n_frames >= 1
            assert np.all(np.isfinite(clip.qpos))
    robot = json.loads((real_run / "clips" / TRANSITIONS[0] / "transition.json").read_text())
    assert robot["source"]["clip"].endswith("RobotExpressive.glb#Idle")


def test_a_no_transition_ships_the_crossfade(real_run):
    from pipeline.store import load_runs

    runs = load_runs(real_run).set_index("transition")
    for name in set(TRANSITIONS) - set(exported(real_run)):
        row = runs.loc[name]
        assert row.status == "no_transition"
        folder = real_run / "clips" / name
        assert {"transition.json", "transition.glb", "transition.bvh"} <= \
            {p.name for p in folder.iterdir()}
        meta = json.loads((folder / "transition.json").read_text())
        assert meta["status"] == "no_transition" and meta["reason"] == row.reason
        assert meta["shipped"] == "crossfade" and meta["verdict"] == "no transition"


def test_real_data_glbs_validate(real_run, validator):
    files = [real_run / "clips" / n / f"{k}.glb" for n in exported(real_run)
             for k in ("transition", "preview")]
    for report in validator(files):
        assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0
