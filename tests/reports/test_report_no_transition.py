"""A transition whose runs found no transition is shown as a failure with its reason."""

from __future__ import annotations

import pandas as pd

from reports.sections import TransitionView, overview_table, transition_card
from reports.transitions import best_runs, no_transition_reason

REASON = "the best fitness 0.00911 (cut at t = 0.300 s) is not above the hard cut's 0.0116"


def runs() -> pd.DataFrame:
    return pd.DataFrame({
        "transition": ["walk-crouch", "walk-crouch", "stand-crouch"],
        "status": ["no_transition", "no_transition", "failed"],
        "reason": ["the best (f = 1e-05) cuts at the first frame", REASON, "boom"],
        "best_fitness": [1e-5, 0.00911, float("nan")], "run_order": [0, 1, 2],
        "run_id": ["a", "b", "c"], "best_path": ["best/a.npy", "best/b.npy", ""]})


def test_the_reason_is_the_best_no_transition_runs(tmp_path):
    r = runs()
    assert best_runs(r, {}, tmp_path) == {"walk-crouch": None, "stand-crouch": None}
    assert no_transition_reason(r, "walk-crouch") == REASON
    assert no_transition_reason(r, "stand-crouch") == ""


def test_card_and_overview_say_no_transition_and_why():
    v = TransitionView("walk-crouch", None, no_transition=REASON)
    card = transition_card(v)
    assert 'data-kind="no-transition"' in card and "No transition." in card
    assert "not above the hard cut&#x27;s 0.0116" in card
    assert "Nothing was exported" in card
    row = overview_table([v, TransitionView("stand-crouch", None)])
    assert "no transition: the best fitness 0.00911" in row and "no ok run" in row


def test_a_falling_best_clip_is_flagged_on_its_card_and_in_the_overview():
    from reports.sections import TransitionView

    row = {"best_fitness": 0.002, "source": "walk", "target": "crouch", "vary": "",
           "value": float("nan"), "schedule": "single", "sampler": "cma", "repeat": 0}
    v = TransitionView("walk-crouch", row, fall="hips at 0.41 m, below 0.59 m", n_frames=40)
    card = transition_card(v)
    assert 'data-kind="fall"' in card and "hips at 0.41 m, below 0.59 m" in card
    assert "falls" in overview_table([v])
    assert 'data-kind="fall"' not in transition_card(TransitionView("walk-crouch", row,
                                                                    n_frames=40))


def test_build_motion_reports_the_fall_of_the_simulated_clip(tmp_path):
    import numpy as np

    from pipeline.jobs import spec_to_json
    from pipeline.motion import ClipState, TransitionSpec, build_problem
    from reports.transitions import build_motion

    spec = TransitionSpec(source=ClipState("walk", 0.8), target=ClipState("crouch", 0.0),
                          min_duration=1.0)
    np.save(tmp_path / "x.npy", build_problem(spec).initial_guess())  # the thesis guess falls
    m = build_motion(tmp_path, {"spec_json": spec_to_json(spec), "best_path": "x.npy"})
    assert m.fall.startswith("hips at") or "touched the ground" in m.fall
