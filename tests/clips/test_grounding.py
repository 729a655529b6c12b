"""Grounding an imported clip: the constant shift and the eased lift of frames that sink."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.clips import grounding, load_clip
from pipeline.clips.bvh import load_bvh_clip
from pipeline.clips.gltf import load_gltf_clip
from pipeline.rig import load_rig

DATA = Path(__file__).resolve().parents[2] / "examples" / "clips"
ROBOT, CMU = DATA / "RobotExpressive.glb", DATA / "cmu_walk.bvh"


def test_a_bump_lifts_its_frame_by_its_depth_and_eases_to_zero():
    fps = 30.0
    frames = np.arange(0.0, 30.0, 0.25)
    lift = grounding.lift_at([[12, 0.008]], frames, fps)
    assert lift[frames == 12.0] == pytest.approx(0.008)
    width = grounding.LIFT_EASE_S * fps  # 3 frames each side
    assert np.all(lift[np.abs(frames - 12.0) >= width] == 0.0)
    assert np.all(lift >= 0.0) and lift.max() == pytest.approx(0.008)
    # raised cosine: no step anywhere, the steepest slope is pi/2 depth per half-width
    assert np.abs(np.diff(lift)).max() <= np.pi / 2 * 0.008 / width * 0.25 + 1e-12


def test_overlapping_bumps_keep_the_larger():
    lift = grounding.lift_at([[10, 0.004], [11, 0.010]], np.arange(20.0), 30.0)
    assert lift[10] >= 0.004 and lift[11] == pytest.approx(0.010)
    assert grounding.lift_at([], np.arange(5.0), 30.0).tolist() == [0.0] * 5


@pytest.mark.parametrize("load", [
    lambda **kw: load_gltf_clip(ROBOT, animation="Walking", **kw),
    lambda **kw: load_bvh_clip(CMU, **kw),
], ids=["robot-walking", "cmu-walk"])
def test_no_imported_frame_sinks_into_the_ground(load):
    clip, raw = load(), load(ground=False)
    rig = load_rig("humanoid30")
    raw_low = grounding.lowest_points(rig, raw.qpos) + clip.notes["retarget"]["ground_shift_m"]
    low = grounding.lowest_points(rig, clip.qpos)
    assert raw_low.min() < -0.005  # the file's own clip sinks more than 5 mm somewhere
    assert low.min() >= -1e-6
    bumps = clip.notes["retarget"]["ground_lift"]["frames"]
    assert [f for f, _ in bumps] == np.flatnonzero(raw_low < 0.0).tolist()
    # what ground_offset says the import did is what it did, frame by frame
    times = np.arange(clip.n_frames) / clip.fps
    np.testing.assert_allclose(clip.qpos[:, 2] - raw.qpos[:, 2],
                               grounding.ground_offset(clip, times), atol=1e-6)  # 1 micrometre
    # only the root's height changes
    np.testing.assert_array_equal(np.delete(clip.qpos, 2, axis=1), np.delete(raw.qpos, 2, axis=1))


def test_clips_that_are_not_retargeted_are_not_moved():
    stand = load_clip("stand")
    assert grounding.ground_offset(stand, np.array([0.0, 0.5])).tolist() == [0.0, 0.0]
