"""A state's own props (``pipeline.motion.props``, ``[[states.NAME.boxes]]``): read from the
manifest, in the scene of the transitions that leave the state and no other, checked against
the state's pose, and round-tripped by the resolved manifest."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.errors import ManifestError
from pipeline.jobs import all_runs, expand
from pipeline.manifest import load_manifest
from pipeline.manifest.resolved import dumps_toml, to_dict
from pipeline.motion.props import goal_transform, with_source_props
from pipeline.motion.spec import Box, Environment

GRAPH = """
name = "props"
seed = 1
[defaults]
samples = 16
random_samples = 8
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[[states.crouch.boxes]]
pos = [-0.6, 0.0, 0.1]
size = [0.1, 0.2, 0.1]
yaw = 10
[environment]
boxes = [{ pos = [3.0, 0.0, 0.2], size = [0.2, 0.2, 0.2] }]
[[transitions]]
pairs = "all"
"""


def _manifest(tmp_path, text=GRAPH):
    path = tmp_path / "m.toml"
    path.write_text(text)
    return load_manifest(path)


def test_the_states_boxes_stand_in_the_scene_of_the_transitions_that_leave_it(tmp_path):
    m = _manifest(tmp_path)
    assert m.state("crouch").boxes == (Box((-0.6, 0.0, 0.1), (0.1, 0.2, 0.1), 10.0),)
    scenes = {(j.spec.source.clip, j.spec.target.clip): j.spec.environment.boxes
              for j in all_runs(expand(m))}
    scene = m.environment.boxes
    assert scenes[("crouch", "stand")] == scene + m.state("crouch").boxes
    assert scenes[("stand", "crouch")] == scene  # into the state: nothing under the goal pose


def test_the_resolved_manifest_keeps_the_states_boxes(tmp_path):
    m = _manifest(tmp_path)
    again = _manifest(tmp_path, dumps_toml(to_dict(m)))
    assert again.state("crouch").boxes == m.state("crouch").boxes


def test_a_box_that_cuts_the_states_own_pose_is_refused_by_its_key(tmp_path):
    cutting = GRAPH.replace("pos = [-0.6, 0.0, 0.1]", "pos = [0.0, 0.0, 0.1]")
    with pytest.raises(ManifestError) as err:
        _manifest(tmp_path, cutting)
    assert err.value.field == "states.crouch.boxes[0]" and "start pose" in str(err.value)


def test_a_bad_box_names_its_field(tmp_path):
    bad = GRAPH.replace("size = [0.1, 0.2, 0.1]", "size = [0.1, 0.2]")
    with pytest.raises(ManifestError) as err:
        _manifest(tmp_path, bad)
    assert "states.crouch.boxes" in str(err.value) and "size" in str(err.value)


def test_with_source_props_appends_after_the_scene():
    env = Environment((Box((1.0, 0.0, 0.1), (0.1, 0.1, 0.1)),))
    seat = (Box((0.0, 0.0, 0.2), (0.2, 0.2, 0.2)),)
    assert with_source_props(env, seat).boxes == env.boxes + seat
    assert with_source_props(env, ()) is env


def test_the_goal_transform_turns_and_moves_the_target_root_onto_the_source_offset():
    start = np.zeros(7)
    start[3] = 1.0  # facing +x
    target = np.zeros(7)
    target[:2] = (5.0, 5.0)
    target[3:7] = (np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4))  # facing +y
    yaw, shift, pivot = goal_transform(start, target, (0.5, 0.0), 0.0)
    assert yaw == pytest.approx(-np.pi / 2)
    np.testing.assert_allclose(pivot + shift, [0.5, 0.0, 0.0])


def test_a_seated_start_resting_on_its_seat_has_not_fallen():
    """RobotExpressive's Sitting with the studio graph's seat: the thighs rest on it from the
    first frame, which is the start's support, not a fall; the same pose without the seat
    drops onto nothing."""
    from pipeline.motion import ClipState, TransitionSpec, build_problem
    from pipeline.motion.falls import rollout_fall
    from pipeline.paths import examples_dir

    from pipeline.clips.bonemaps import EXAMPLE_MAPS

    sit = ClipState(str(examples_dir() / "RobotExpressive.glb#Sitting"), 0.4,
                    tuple(sorted(EXAMPLE_MAPS["robot-expressive"].items())))
    seat = Environment((Box((-0.35, -0.004, 0.255), (0.2, 0.2, 0.255)),))
    problem = build_problem(TransitionSpec(source=sit, target=ClipState("stand", 1.0),
                                           environment=seat))
    rollout = problem.simulate(problem.initial_guess()[None])[0]
    names = problem.rig.bone_names
    thighs = [names.index(n) for n in ("LeftUpperLeg", "RightUpperLeg")]
    settled = rollout.times <= rollout.times[0] + 0.1
    assert rollout.touching[settled][:, thighs].any()  # seated on it from the start
    assert "UpperLeg" not in rollout_fall(problem, rollout, 5).reason
    assert abs(rollout.qpos[5, 2] - problem.start.qpos[2]) < 0.05  # it holds the body up
