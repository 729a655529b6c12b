"""pipeline.motion.falls (did the clip fall), pipeline.motion.moving (how fast a state moves)
and the defaults policy's classifier and resolver (pipeline.defaults) on real clips."""

import math

import numpy as np
import pytest

from pipeline import defaults as policy
from pipeline.errors import ConfigError
from pipeline.motion import ClipState, Sigmas, TransitionSpec, build_problem
from pipeline.motion.falls import allowed_contacts, check_fall, hips_threshold
from pipeline.paths import project_root


def test_hips_threshold_is_60_percent_of_standing_unless_the_target_is_lower():
    assert hips_threshold(0.98, 0.70) == pytest.approx(0.6 * 0.98)  # crouch: 71% of standing
    assert hips_threshold(0.70, 0.98) == pytest.approx(0.6 * 0.98)
    assert hips_threshold(0.98, 0.40) == pytest.approx(0.8 * 0.40)  # a sitting target


def test_hands_may_touch_only_when_the_goal_puts_them_on_the_ground():
    names = ("Hips", "LeftHand", "RightHand", "LeftFoot", "RightFoot")
    goal = np.array([[0, 0, 0.7], [0, 0, 0.05], [0, 0, 0.5], [0, 0, 0.05], [0, 0, 0.05]])
    assert allowed_contacts(names, ("LeftFoot", "RightFoot"), goal).tolist() == [
        False, True, False, True, True]


def test_check_fall_reports_the_first_bad_frame_and_why():
    allowed = np.array([False, False, True, True])
    names = ("Hips", "Head", "LeftFoot", "RightFoot")
    hips = np.array([0.95, 0.9, 0.8, 0.5])
    touch = np.zeros((4, 4), bool)
    touch[:, 2:] = True
    f = check_fall(hips, touch, allowed, 0.59, names)
    assert (f.fell, f.frame, f.min_hips) == (True, 3, 0.5)
    assert f.reason == "hips at 0.50 m, below 0.59 m"
    touch[1, 1] = True
    f = check_fall(hips, touch, allowed, 0.59, names)
    assert (f.fell, f.frame, f.reason) == (True, 1, "Head touched the ground")
    assert not check_fall(hips[:3], touch[:1].repeat(3, 0), allowed, 0.59, names).fell


def _classify(source, target):
    return policy.classify("humanoid30", source, target)


def test_a_transition_moves_when_either_end_does_and_says_why():
    walk, crouch, stand = ClipState("walk", 0.8), ClipState("crouch", 0.0), ClipState("stand", 1.0)
    still, out, into = _classify(stand, crouch), _classify(walk, crouch), _classify(crouch, walk)
    both = _classify(walk, ClipState("walk", 0.3))
    assert [m.case for m in (still, out, into, both)] == [
        policy.STILL, policy.OUT_OF_MOTION, policy.INTO_MOTION, policy.INTO_MOTION]
    assert (still.moves, out.moves, into.moves) == (False, True, True)
    assert out.source_speed > 1.0 and out.target_speed < 0.01  # a walk at about 1.2 m/s
    assert (into.source_speed, into.target_speed) == (out.target_speed, out.source_speed)
    assert out.why("walk", "crouch") == (f"out of motion (walk {out.source_speed:.2f} m/s > 0.25 "
                                         f"m/s, crouch {out.target_speed:.2f} m/s <= 0.25 m/s)")


def test_a_cycle_authored_in_place_is_its_own_case_and_keeps_its_root_goal():
    """RobotExpressive's Walking moves by its feet (1.0 m/s) while its root stays put (0.01
    m/s): out of it the root goal stays at the leave position and there is no tail; the built-in
    walk's root travels, so out of it the root goal is off and the tail on."""
    robot = ClipState(str(project_root() / "examples/clips/RobotExpressive.glb") + "#Walking",
                      0.5)
    cycle = _classify(robot, ClipState("crouch", 0.0))
    walk = _classify(ClipState("walk", 0.8), ClipState("crouch", 0.0))
    assert (cycle.case, walk.case) == (policy.OUT_OF_PLACE_CYCLE, policy.OUT_OF_MOTION)
    assert cycle.source_speed > policy.MOVING_SPEED >= cycle.source_root_speed
    assert walk.source_root_speed > policy.MOVING_SPEED
    assert "its root 0.01 m/s <= 0.25 m/s" in cycle.why()
    in_place, travels = policy.resolve(cycle), policy.resolve(walk)
    assert (in_place.sigmas.R, in_place.tail) == (0.2, None)
    assert math.isinf(travels.sigmas.R) and travels.tail is not None
    assert in_place.balance == travels.balance and in_place.sigmas.P == travels.sigmas.P


def test_an_unloadable_clip_names_the_end_it_is_at():
    with pytest.raises(ConfigError) as e:
        _classify(ClipState("stand", 1.0), ClipState("no-such-clip"))
    assert e.value.field == "target" and "no-such-clip" in str(e.value)


@pytest.mark.parametrize("case", policy.CASES)
def test_auto_takes_the_case_defaults_and_anything_given_wins(case):
    motion = policy.Motion(case, 0.0, 0.0)
    d = policy.DEFAULTS[case]
    everything = policy.resolve(motion)
    assert (everything.sigmas, everything.balance, everything.guess) == (d.sigmas, d.balance,
                                                                          d.guess)
    assert everything.auto == frozenset(policy.AUTO_SETTINGS)
    given = policy.resolve(motion, sigmas={"P": 0.3, "V": 0.5, "J": policy.AUTO},
                           balance=None, guess=policy.AUTO)
    assert (given.sigmas.P, given.sigmas.V, given.sigmas.J) == (0.3, 0.5, d.sigmas.J)
    assert (given.sigmas.R, given.sigmas.S) == (d.sigmas.R, d.sigmas.S)
    assert given.balance is None and given.guess == d.guess
    assert given.auto == frozenset(policy.AUTO_SETTINGS) - {"sigma.P", "balance"}


def test_a_still_transition_gets_what_a_bare_core_spec_has():
    """Still transitions run the thesis's method on the core's defaults, so their run ids,
    seeds and results are those of before the policy (the golden tests)."""
    bare = TransitionSpec(source=ClipState("stand", 1.0), target=ClipState("crouch", 0.0))
    r = policy.resolve(_classify(bare.source, bare.target))
    assert (r.sigmas, r.balance, r.guess) == (bare.sigmas, bare.balance, bare.guess)
    assert r.sigmas == Sigmas() and bare.min_duration == policy.MIN_DURATION
    assert (bare.control_points, bare.velocity_window, bare.head_penalty, bare.chest_penalty) \
        == (policy.CONTROL_POINTS, policy.VELOCITY_WINDOW, policy.HEAD_PENALTY,
            policy.CHEST_PENALTY)
    from pipeline.motion.spec import FOOTSTEP_M

    assert FOOTSTEP_M == policy.FOOTSTEP
    from pipeline.clipend.options import DEFAULT_END, END_TREATMENTS

    assert DEFAULT_END == policy.END and policy.END in END_TREATMENTS  # a bare clip's end


def test_the_moving_sigma_j_keeps_a_simulated_footstep_in_the_fitness():
    """sigma_J = 100 is calibrated on stand -> crouch: a footstep's contact impacts (walk ->
    crouch's crossfade guess, balance layer on) zero the jerk factor there; the moving cases'
    sigma_J leaves it a usable factor, and so must any value the policy ships."""
    spec = TransitionSpec(source=ClipState("walk", 0.8), target=ClipState("crouch", 0.0))
    r = policy.resolve(_classify(spec.source, spec.target))
    problem = build_problem(TransitionSpec(source=spec.source, target=spec.target,
                                           sigmas=r.sigmas, balance=r.balance, guess=r.guess))
    mu_j = problem.evaluate(problem.initial_guess()).mu_J

    def factor(sigma_j):
        return math.exp(-0.5 * mu_j / sigma_j ** 2)
    assert mu_j > 1e5, "the guess takes a step"
    assert factor(policy.DEFAULTS[policy.STILL].sigmas.J) < 1e-30
    for case in (policy.OUT_OF_MOTION, policy.INTO_MOTION):
        assert factor(policy.DEFAULTS[case].sigmas.J) > 0.05, case


def test_a_sigma_that_differs_between_cases_is_one_auto_chooses():
    """The manifest gives the sigmas outside AUTO_SIGMAS as written (or the policy's base),
    so a case default that differed there would never be used: any sigma a case changes must
    be auto, and the docs' table marks the others "not auto"."""
    for n in Sigmas.NAMES:
        values = {getattr(d.sigmas, n) for d in policy.DEFAULTS.values()}
        if n not in policy.AUTO_SIGMAS:
            assert values == {getattr(policy.BASE_SIGMAS, n)}, n
    assert policy.BASE_SIGMAS == policy.DEFAULTS[policy.STILL].sigmas
