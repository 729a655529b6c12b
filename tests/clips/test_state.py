"""Clips and the states taken from them (docs/design.md#states)."""

import math

import numpy as np
import pytest

from pipeline.clips import Clip, Kinematics, heading_of, load_clip, state_at
from pipeline.errors import ClipError
from pipeline.motion import ClipState, TransitionSpec, build_problem
from pipeline.rig import load_rig


@pytest.fixture(scope="module")
def kin():
    return Kinematics(load_rig("humanoid30"))


def _moving_clip(speed: float, yaw: float = 0.0) -> Clip:
    fps, n = 60.0, 121
    q = np.zeros((n, 37))
    t = np.arange(n) / fps
    q[:, 0] = speed * t * math.cos(yaw)
    q[:, 1] = speed * t * math.sin(yaw)
    q[:, 2] = 1.0
    q[:, 3], q[:, 6] = math.cos(yaw / 2), math.sin(yaw / 2)
    return Clip("moving", "humanoid30", fps, q)


def test_constant_speed_clip_gives_that_speed(kin):
    s = state_at(_moving_clip(1.5), 1.0, kin)
    assert s.qvel[:3] == pytest.approx([1.5, 0.0, 0.0])
    assert np.allclose(s.body_vel, [1.5, 0.0, 0.0])
    assert np.allclose(s.qvel[3:], 0.0)


def test_state_at_clip_start_uses_a_forward_difference(kin):
    s = state_at(_moving_clip(0.8), 0.0, kin, window=0.2)
    assert s.qvel[0] == pytest.approx(0.8)


def test_velocity_window_is_configurable(kin):
    clip = load_clip("walk")
    a, b = state_at(clip, 1.0, kin, window=0.2), state_at(clip, 1.0, kin, window=0.05)
    assert not np.allclose(a.body_vel, b.body_vel)


def test_clip_sampling_interpolates_between_frames():
    clip = _moving_clip(1.0)
    assert clip.sample(0.5 + 0.5 / 60)[0] == pytest.approx(0.5 + 0.5 / 60)


def test_heading_of_yawed_root():
    assert heading_of(_moving_clip(1.0, yaw=0.7).qpos[0]) == pytest.approx(0.7)


def test_goal_offset_and_heading_are_in_the_source_heading_frame():
    spec = TransitionSpec(source=ClipState("stand", 1.0), target=ClipState("crouch", 0.0),
                          root_offset=(0.4, 0.1), heading=90.0)
    p = build_problem(spec)
    h = heading_of(p.start.qpos)
    c, s = math.cos(h), math.sin(h)
    want = p.start.qpos[:2] + [c * 0.4 - s * 0.1, s * 0.4 + c * 0.1]
    assert p.goal.state.qpos[:2] == pytest.approx(want, abs=1e-9)
    assert heading_of(p.goal.state.qpos) == pytest.approx(h + math.pi / 2, abs=1e-9)
    # the goal's velocities and relative pose turn with it
    plain = build_problem(TransitionSpec(source=ClipState("stand", 1.0),
                                         target=ClipState("crouch", 0.0)))
    assert np.linalg.norm(p.goal.rel_pos, axis=1) == pytest.approx(
        np.linalg.norm(plain.goal.rel_pos, axis=1))


def test_builtin_clips_exist_and_are_grounded(kin):
    import mujoco

    from pipeline.clips.authored import lowest_foot_point

    rig = load_rig("humanoid30")
    for name in ("stand", "crouch", "walk"):
        clip = load_clip(name)
        assert clip.duration > 1.0
        kin.data.qpos[:] = clip.sample(0.0)
        mujoco.mj_kinematics(kin.model, kin.data)
        assert lowest_foot_point(rig, kin.model, kin.data) == pytest.approx(0.0, abs=1e-9)


def test_crouch_knees_near_90_degrees():
    knee = load_rig("humanoid30").joint_names.index("LeftLowerLeg_flex")
    assert 80 <= math.degrees(load_clip("crouch").sample(0.0)[7 + knee]) <= 100


def test_walk_moves_forward_at_walking_speed(kin):
    s = state_at(load_clip("walk"), 1.0, kin)
    assert 0.8 < s.qvel[0] < 1.6


def test_clip_with_nan_is_refused():
    q = _moving_clip(1.0).qpos.copy()
    q[5, 9] = np.nan
    with pytest.raises(ClipError, match="frame 5") as info:
        Clip("bad", "humanoid30", 60.0, q)
    assert info.value.field == "frames"


def test_time_outside_the_clip_is_refused(kin):
    with pytest.raises(ClipError, match="outside the clip") as info:
        state_at(load_clip("stand"), 12.0, kin)
    assert info.value.field == "at"


def test_unknown_builtin_clip_lists_the_builtins():
    with pytest.raises(ClipError, match="stand"):
        load_clip("sprint")


def test_authored_clip_errors_name_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[[keys]]\nt = 0.0\njoints = { LeftKnee = 3.0 }\n')
    with pytest.raises(ClipError, match="LeftKnee") as info:
        load_clip(str(bad))
    assert "keys[0].joints" in str(info.value) and str(bad) in str(info.value)
