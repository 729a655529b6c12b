"""The crossfade initial guess (pipeline.motion.guesses) against hand-computed values."""

import numpy as np
import pytest

from pipeline.clips import load_clip
from pipeline.errors import ConfigError
from pipeline.motion import ClipState, TransitionSpec, build_problem
from pipeline.motion.guesses import (
    CrossfadeGuess, crossfade_angles, crossfade_controls, smoothstep,
)
from pipeline.motion.params import MAX_DURATION


def test_smoothstep():
    assert smoothstep(np.array([-1.0, 0.0, 0.5, 1.0, 2.0])).tolist() == [0, 0, 0.5, 1, 1]
    assert smoothstep(np.array([0.25]))[0] == pytest.approx(3 / 16 - 2 / 64)


def test_the_source_plays_on_then_blends_into_the_target_at_its_enter_time():
    walk, crouch = load_clip("walk"), load_clip("crouch")
    g = CrossfadeGuess(delay=0.3, blend=0.5, lead=0.0, torque=1.0)
    a = crossfade_angles(walk, 0.8, crouch, 0.0, np.array([0.0, 0.2, 0.55, 0.8]), g)
    np.testing.assert_allclose(a[0], walk.sample(0.8)[7:])
    np.testing.assert_allclose(a[1], walk.sample(1.0)[7:])  # still in the delay: the source
    w = 0.5  # smoothstep((0.55 - 0.3) / 0.5)
    np.testing.assert_allclose(a[2], walk.sample(1.35)[7:] + w * (crouch.sample(0.0)[7:]
                                                                    - walk.sample(1.35)[7:]))
    np.testing.assert_allclose(a[3], crouch.sample(0.0)[7:])


def test_control_points_span_delay_plus_blend_with_the_lead():
    p = build_problem(TransitionSpec(source=ClipState("walk", 0.8),
                                     target=ClipState("crouch", 0.0), control_points=8))
    walk, crouch = load_clip("walk"), load_clip("crouch")
    g = CrossfadeGuess(delay=0.3, blend=0.5, lead=0.05, torque=0.5)
    c = crossfade_controls(p.space, walk, 0.8, crouch, 0.0, g)
    assert c.durations.tolist() == pytest.approx([0.1] * 8)
    want = crossfade_angles(walk, 0.8, crouch, 0.0, 0.1 * np.arange(1, 9) + 0.05, g)
    np.testing.assert_allclose(c.targets, np.clip(want, p.space.lo, p.space.hi))
    assert (c.limits == 0.5 * p.rig.torque_max).all()
    long = crossfade_controls(p.space, walk, 0.8, crouch, 0.0, CrossfadeGuess(10.0, 10.0))
    assert long.durations.max() == MAX_DURATION


def test_the_problem_starts_from_it_when_asked():
    walk, crouch = load_clip("walk"), load_clip("crouch")
    g = CrossfadeGuess()
    p = build_problem(TransitionSpec(source=ClipState("walk", 0.8),
                                     target=ClipState("crouch", 0.0), guess=g))
    x = p.space.encode(crossfade_controls(p.space, walk, 0.8, crouch, 0.0, g))
    np.testing.assert_array_equal(p.initial_guess(), x)
    thesis = build_problem(TransitionSpec(source=ClipState("walk", 0.8),
                                          target=ClipState("crouch", 0.0)))
    assert not np.array_equal(thesis.initial_guess(), x)


@pytest.mark.parametrize("kw, field", [({"delay": -1}, "guess.delay"),
                                       ({"blend": 0}, "guess.blend"),
                                       ({"torque": 1.5}, "guess.torque"),
                                       ({"lead": True}, "guess.lead")])
def test_parameters_are_validated(kw, field):
    with pytest.raises(ConfigError) as info:
        CrossfadeGuess(**kw)
    assert info.value.field == field
