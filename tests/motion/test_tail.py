"""pipeline.motion.tail: the simulation goes on into the target clip after the last control point."""

from dataclasses import replace

import numpy as np
import pytest

from pipeline.errors import ConfigError
from pipeline.jobs import spec_from_json, spec_to_json
from pipeline.motion import ClipState, TransitionSpec, build_problem
from pipeline.motion.tail import TrackedTail, clip_targets, extend, ramp_weight


def test_bad_tail_parameters_name_their_field():
    with pytest.raises(ConfigError, match="tail.duration"):
        TrackedTail(duration=0.0)
    with pytest.raises(ConfigError, match="tail.lead"):
        TrackedTail(lead=-0.1)
    with pytest.raises(ConfigError, match="tail.ramp"):
        TrackedTail(ramp=float("nan"))
    with pytest.raises(ConfigError, match="tail.start"):
        TrackedTail(start=float("inf"))
    assert TrackedTail(start=-0.4).start == -0.4  # before the enter time: allowed


def test_the_ramp_decays_the_offset_smoothly_to_zero():
    w = ramp_weight(10, 0.05, 0.3)
    assert w[0] < 1.0 and np.all(np.diff(w) <= 0)
    assert w[5:].tolist() == [0.0] * 5  # gone after 0.3 s (step 6 of 0.05 s)
    assert ramp_weight(3, 0.1, 0.0).tolist() == [0.0, 0.0, 0.0]


def test_extend_appends_the_clip_targets_and_holds_the_last_limits():
    targets, limits = np.zeros((4, 2)), np.full((4, 2), 7.0)
    clip = np.array([[1.0, 2.0]] * 6)
    t, lim = extend(targets, limits, clip, 0.1, 0.3)
    assert t.shape == (10, 2) and lim.shape == (10, 2)
    assert np.all(lim == 7.0)
    assert t[:4].tolist() == targets.tolist()
    assert 0.0 < t[4, 0] < 1.0 and t[-1].tolist() == [1.0, 2.0]  # from the last target to the clip
    assert np.all(np.diff(t[3:, 1]) >= 0)


@pytest.fixture(scope="module")
def specs():
    base = TransitionSpec(source=ClipState("stand", 1.0), target=ClipState("crouch", 0.0))
    return base, replace(base, tail=TrackedTail(duration=0.25))


def test_the_tail_follows_the_target_clip_and_lengthens_the_simulation(specs):
    base, tailed = specs
    p0, p1 = build_problem(base), build_problem(tailed)
    x = p0.initial_guess()
    s0, s1 = p0.schedule(x), p1.schedule(x)
    n = int(round(0.25 / (1 / 240)))
    assert s1.n_steps == s0.n_steps + n
    assert np.array_equal(s1.targets[:s0.n_steps], s0.targets)
    from pipeline.clips import load_clip

    crouch = clip_targets(load_clip("crouch", rig="humanoid30"), 0.0, tailed.tail, 1 / 240,
                          p1.rig.joint_range)
    assert np.allclose(s1.targets[-1], crouch[-1])  # the ramp is over: the clip's own angles
    r0, r1 = p0.simulate(x[None])[0], p1.simulate(x[None])[0]
    assert len(r1.times) > len(r0.times)
    # the cut is searched over the tail too: never worse than without it (same frames first)
    assert p1.score(r1).f_E >= p0.score(r0).f_E


def test_a_tail_is_part_of_the_spec_identity_only_when_on(specs):
    base, tailed = specs
    assert "tail" not in spec_to_json(base)
    assert spec_from_json(spec_to_json(tailed)) == tailed
    assert spec_from_json(spec_to_json(base)) == base
    assert "start" not in spec_to_json(tailed), "a tail from the enter time keeps its old id"
    early = replace(tailed, tail=replace(tailed.tail, start=-0.4))
    assert '"start":-0.4' in spec_to_json(early).replace(" ", "")
    assert spec_from_json(spec_to_json(early)) == early


def test_a_tail_started_before_the_enter_time_follows_the_frames_up_to_it():
    from pipeline.clips import load_clip

    clip = load_clip("walk", rig="humanoid30")
    dt, tail = 1 / 240, TrackedTail(duration=0.4, lead=0.0, ramp=0.0, start=-0.4)
    rng = np.array([[-10.0, 10.0]] * (clip.qpos.shape[1] - 7))
    angles = clip_targets(clip, 0.8, tail, dt, rng)
    np.testing.assert_allclose(angles[0], clip.sample(0.4)[7:])
    np.testing.assert_allclose(angles[-1], clip.sample(0.8 - dt)[7:])
    early = clip_targets(clip, 0.1, tail, dt, rng)  # before the clip's start: its first frame
    np.testing.assert_allclose(early[0], clip.sample(0.0)[7:])


MANIFEST = """
name = "t"
seed = 3
[defaults]
samples = 100
random_samples = 10
{tail}
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[[transitions]]
from = "stand"
to = "crouch"
"""


@pytest.mark.parametrize("line, expected", [
    ("tail = false", None), ("tail = true", TrackedTail()),
    ("tail = { duration = 0.6, ramp = 0.1 }", TrackedTail(duration=0.6, ramp=0.1)),
    ("tail = { start = -0.4 }", TrackedTail(start=-0.4)),
])
def test_the_manifest_sets_the_tail_and_its_resolved_copy_keeps_it(tmp_path, line, expected):
    from pipeline.jobs import expand
    from pipeline.manifest import dumps_toml, load_manifest, to_dict

    path = tmp_path / "m.toml"
    path.write_text(MANIFEST.format(tail=line))
    m = load_manifest(path)
    assert m.transitions[0].settings.tail == expected
    again = tmp_path / "r.toml"
    again.write_text(dumps_toml(to_dict(m)))
    assert load_manifest(again).transitions[0].settings.tail == expected
    spec = expand(m)[0].runs[0].spec
    assert spec.tail == expected


@pytest.mark.parametrize("line, words", [
    ('tail = "yes"', 'expected "auto", true, false or a table'),
    ("tail = { duration = 0 }", "tail.duration"),
    ("tail = { lenght = 0.4 }", "lenght"),
])
def test_a_bad_tail_is_one_error_naming_it(tmp_path, line, words):
    from pipeline.errors import ManifestError
    from pipeline.manifest import load_manifest

    path = tmp_path / "m.toml"
    path.write_text(MANIFEST.format(tail=line))
    with pytest.raises(ManifestError, match=words):
        load_manifest(path)
