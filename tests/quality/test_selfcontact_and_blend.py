"""Self-collision measured on posed rigs, a fall never ships as physics, and the inertialized
crossfade that ships where physics loses: all on the real rig and clips with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.clips import load_clip
from pipeline.quality.blend import inertialized_crossfade
from pipeline.quality.crossfade import Placement, crossfade_frames
from pipeline.quality.kinematics import ClipKinematics
from pipeline.quality.metrics import ClipMetrics, seam_velocity_jump
from pipeline.quality.record import shipped_for
from pipeline.quality.selfcontact import self_contact
from pipeline.quality.verdict import CROSSFADE_BETTER, PHYSICS_BETTER, checks, verdict
from pipeline.rig import load_rig

RIG = load_rig("humanoid30")
FPS = 30.0


def _pose(**angles: float) -> np.ndarray:
    m = RIG.base_model()
    q = np.zeros(m.nq)
    q[2], q[3] = 1.0, 1.0
    for joint, a in angles.items():
        q[m.jnt_qposadr[m.joint(joint).id]] = a
    return q


def test_the_rest_pose_and_the_builtin_clips_do_not_overlap_themselves():
    # the upper arms overlap the chest capsule at rest, but they are its children: not counted
    assert self_contact(RIG, _pose()[None]).worst == 0.0
    for name in ("stand", "crouch", "walk"):
        contact = self_contact(RIG, load_clip(name, rig="humanoid30").qpos)
        assert contact.worst == 0.0 and contact.worst_pair == ("", "")


def test_crossed_legs_measure_their_overlap_and_name_the_bodies():
    # the right leg swung 0.3 rad across the left: the shins' capsules (radius 0.05 m, 0.18 m
    # apart at rest) meet fully, 0.1 m deep
    q = _pose(RightUpperLeg_abduct=-0.3)
    contact = self_contact(RIG, np.array([_pose(), q]))
    assert contact.depth[0] == 0.0
    assert contact.depth[1] == pytest.approx(0.1, abs=2e-3)
    assert set(contact.worst_pair) == {"LeftLowerLeg", "RightLowerLeg"}


def test_measuring_leaves_the_simulated_model_alone():
    model = RIG.base_model()
    before = (model.geom_contype.copy(), model.geom_conaffinity.copy())
    self_contact(RIG, _pose(RightUpperLeg_abduct=-0.3)[None])
    np.testing.assert_array_equal(RIG.base_model().geom_contype, before[0])
    np.testing.assert_array_equal(RIG.base_model().geom_conaffinity, before[1])


def _m(slide=0.05, pen=0.001, seam_out=0.1, jerk=100.0):
    return ClipMetrics(slide, pen, 0.0, 0.1, seam_out, jerk)


def test_a_clip_that_falls_is_crossfade_better_and_ships_the_crossfade():
    phys, cross, raw = _m(), _m(slide=0.5, pen=0.05, seam_out=1.0), _m(jerk=100.0)
    assert verdict(phys, cross, raw, n_frames=20, fell=False) == PHYSICS_BETTER
    assert verdict(phys, cross, raw, n_frames=20, fell=True) == CROSSFADE_BETTER
    [fall] = [c for c in checks(phys, cross, raw, n_frames=20, fell=True) if c.name == "falls"]
    assert (fall.value, fall.limit, fall.ok) == (1.0, 0.0, False)
    assert shipped_for(CROSSFADE_BETTER) == "crossfade" and shipped_for("no transition") == \
        "crossfade"
    assert shipped_for(PHYSICS_BETTER) == shipped_for("mixed") == "physics"


def _bones(frames: np.ndarray) -> np.ndarray:
    return ClipKinematics.of(RIG, frames).body_pos


def test_the_inertialized_crossfade_joins_both_clips_without_a_velocity_jump():
    walk, crouch = load_clip("walk", rig="humanoid30"), load_clip("crouch", rig="humanoid30")
    leave, enter, n = 0.8, 0.0, 16
    goal = walk.sample(leave).copy()
    goal[3:] = crouch.sample(enter)[3:]
    goal[0] += 0.3
    place = Placement.between(crouch.sample(enter), goal)
    frames = inertialized_crossfade(RIG.base_model(), walk, leave, crouch, enter, place, n, FPS)
    linear = crossfade_frames(walk, leave, crouch, enter, place, n, FPS)
    assert frames.shape == linear.shape == (n, 7 + RIG.n_joints)
    np.testing.assert_allclose(frames[0], walk.sample(leave), atol=1e-12)
    np.testing.assert_allclose(frames[-1], place.apply(crouch.sample(enter)), atol=1e-12)
    before = _bones(np.array([walk.sample(leave - 2 / FPS), walk.sample(leave - 1 / FPS)]))
    after = _bones(place.apply(np.array([crouch.sample(enter + k / FPS) for k in (1, 2)])))
    jumps = {}
    for name, f in (("inertialized", frames), ("linear", linear)):
        b = _bones(f)
        jumps[name] = (seam_velocity_jump(before, b[:2], FPS),
                       seam_velocity_jump(b[-2:], after, FPS))
    # what is left is the one-frame differences' own curvature, a few times smaller
    assert jumps["inertialized"][0] < jumps["linear"][0] / 4
    assert jumps["inertialized"][1] < jumps["linear"][1] / 4
