"""``pipeline.motion.run_status.judge``: when a run's best is no transition, and why."""

import math

import pytest

from pipeline.motion.run_status import RUN_NO_TRANSITION, RUN_OK, judge


def best(fitness=0.2, t_max=0.5, i_max=30, status="ok"):
    return {"fitness": fitness, "t_max": t_max, "i_max": i_max, "status": status}


def test_a_best_above_the_hard_cut_after_min_duration_is_a_transition():
    assert judge(best(), hard_cut=0.1, min_duration=0.3) == (RUN_OK, "")


@pytest.mark.parametrize("b, words", [
    ({}, "no valid sample"),
    (best(fitness=0.0), "no valid sample"),
    (best(status="too_short"), "no valid sample"),
    (best(t_max=0.0, i_max=0), "cuts at the first frame: a hard cut"),
    (best(t_max=0.2, i_max=12), "cuts at t = 0.200 s, before min_duration = 0.3 s"),
    (best(fitness=0.1), "the best fitness 0.1 (cut at t = 0.500 s) is not above the hard cut's 0.1"),
    (best(fitness=0.05), "is not above the hard cut's 0.1"),
])
def test_nothing_better_than_the_start_is_no_transition(b, words):
    status, reason = judge(b, hard_cut=0.1, min_duration=0.3)
    assert status == RUN_NO_TRANSITION and words in reason, reason


def test_the_hard_cut_comparison_allows_for_last_bit_differences():
    h = 0.1
    assert judge(best(fitness=h * (1 + 1e-12)), hard_cut=h, min_duration=0.0)[0] == \
        RUN_NO_TRANSITION
    assert judge(best(fitness=h * (1 + 1e-6)), hard_cut=h, min_duration=0.0)[0] == RUN_OK


def test_the_thesis_method_allows_short_cuts_but_not_the_first_frame():
    assert judge(best(t_max=1 / 60, i_max=1), hard_cut=0.1, min_duration=0.0)[0] == RUN_OK
    assert judge(best(t_max=0.0, i_max=0), hard_cut=0.1, min_duration=0.0)[0] == \
        RUN_NO_TRANSITION


def test_without_a_hard_cut_only_the_time_rules_apply():
    assert judge(best(fitness=1e-9), hard_cut=math.nan, min_duration=0.3)[0] == RUN_OK


def test_the_reason_says_when_the_jerk_goal_kept_the_best_below_the_hard_cut():
    b = {**best(fitness=1e-14), "mu_J": 6e5}
    _, reason = judge(b, hard_cut=1e-4, min_duration=0.3, sigma_j=100.0)
    assert "the jerk goal dominates (mu_J = 6e+05 (m/s^3)^2 at sigma_J = 100)" in reason
    _, reason = judge(b, hard_cut=1e-4, min_duration=0.3, sigma_j=1000.0)
    assert "jerk" not in reason
