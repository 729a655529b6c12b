"""The optional foot-slip goal (docs/design.md#optional-goals): hand-computed values, and the
thesis's fitness kept bit-identical while it is off (golden values recorded before the goal
existed)."""

import math

import numpy as np
import pytest

from pipeline.jobs import spec_dict, spec_from_json, spec_to_json
from pipeline.motion import ClipState, Sigmas, TransitionSpec, build_problem
from pipeline.motion import goals

# min_duration 0: the cut over every frame, as when the golden values were recorded
SPEC = TransitionSpec(source=ClipState("stand", 1.0), target=ClipState("crouch", 0.0),
                      root_offset=(0.4, 0.0), min_duration=0.0)
# fitness, f_E, mu_J and i_max of the initial guess and three perturbations of it
# (rng(12), 0.05 sigma), recorded with the code before the optional goals were added
GOLDEN = [(0.01626556891143492, 0.02032093360070233, 4452.020592205807, 39),
          (0.006714473645156269, 0.024047211251950626, 25515.071832026162, 43),
          (0.013268146988387013, 0.02319450229232511, 11170.981619906155, 43),
          (0.011231929635219727, 0.01123202480984881, 0.16947083705257426, 0)]


def _samples(problem):
    rng = np.random.default_rng(12)
    x0 = problem.initial_guess()
    return np.vstack([x0, np.clip(x0 + 0.05 * rng.standard_normal((3, problem.dim)), 0, 1)])


def test_foot_slip_by_hand():
    vel = np.array([[[3.0, 4.0, 9.0], [1.0, 0.0, 0.0]],
                    [[0.0, 2.0, -5.0], [0.0, 0.0, 0.0]]])  # (F=2, feet=2, 3), m/s
    grounded = np.array([[True, False], [True, True]])
    # horizontal speeds squared of the grounded entries: 25, 4, 0 (z ignored)
    assert goals.foot_slip(vel, grounded) == pytest.approx((25 + 4 + 0) / 3)
    assert goals.foot_slip(vel, np.zeros((2, 2), bool)) == 0.0
    assert goals.optional_factor(0.02, 0.1) == pytest.approx(math.exp(-1.0))
    assert goals.optional_factor(5.0, math.inf) == 1.0


def test_fitness_is_bit_identical_with_the_optional_goals_off():
    problem = build_problem(SPEC)
    for r, (f, f_e, mu_j, i) in zip(problem.evaluate_batch(_samples(problem)), GOLDEN):
        assert (r.fitness, r.f_E, r.mu_J, r.i_max) == (f, f_e, mu_j, i)
        assert math.isnan(r.mu_S)


def test_foot_slip_goal_scales_the_fitness_by_its_factor():
    problem = build_problem(SPEC).with_sigmas(Sigmas(S=0.1))
    X = _samples(problem)
    for r, (f, *_rest) in zip(problem.evaluate_batch(X), GOLDEN):
        assert r.mu_S >= 0.0
        assert r.fitness == pytest.approx(f * math.exp(-0.5 * r.mu_S / 0.01), rel=1e-12)


def test_an_optional_goal_that_is_off_is_not_in_the_identity():
    assert "S" not in spec_dict(SPEC)["sigmas"]  # so run ids and seeds stay as they were
    on = SPEC.with_sigmas(Sigmas(S=0.1))
    assert spec_dict(on)["sigmas"]["S"] == 0.1
    assert spec_from_json(spec_to_json(on)) == on
    assert spec_from_json(spec_to_json(SPEC)) == SPEC
