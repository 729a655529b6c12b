"""Where the exported clip is cut (``pipeline.export.cut``): the candidates, the choice on a
real run's best trajectory, and the export and the report agreeing on it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.export.cut import before_fall, candidate_cuts, choose_cut
from pipeline.jobs import spec_from_json
from pipeline.motion import build_problem
from pipeline.quality.verdict import PHYSICS_BETTER, SEVERITY
from pipeline.store import load_runs

TIMES = np.arange(100) / 60.0  # a 60 Hz simulation


def test_candidates_start_at_the_fitness_cut_and_alternate_outwards_one_frame_apart():
    cuts = candidate_cuts(TIMES, 50, 0, frame_s=1 / 30, before=0.1, after=0.1)
    assert cuts == [50, 52, 48, 54, 46, 56, 44]


def test_candidates_stay_after_the_first_cut_frame_and_inside_the_simulation():
    cuts = candidate_cuts(TIMES, 95, 92, frame_s=1 / 30, before=0.3, after=0.4)
    assert cuts == [95, 97, 93, 99]
    assert candidate_cuts(TIMES[:1], 0, 0, frame_s=1 / 30) == [0]


def test_when_every_cut_falls_the_cuts_before_the_fall_are_tried_latest_first():
    """A trajectory that falls at frame 20 (60 Hz) can still ship cut at frame 19 or before,
    one 30 Hz export frame apart, never before the first cut frame nor twice."""
    assert before_fall(TIMES, 20, 12, frame_s=1 / 30, tried={17}) == [19, 15, 13]
    assert before_fall(TIMES, 20, 25, frame_s=1 / 30, tried=set()) == []  # falls too soon
    assert before_fall(TIMES, -1, 0, frame_s=1 / 30, tried=set()) == []  # never falls


@pytest.fixture(scope="module")
def best(run_dir):
    row = load_runs(run_dir).set_index("transition").loc["stand-crouch"]
    problem = build_problem(spec_from_json(row.spec_json))
    rollout = problem.simulate(np.load(run_dir / row.best_path)[None])[0]
    return problem, rollout, problem.score(rollout)


def test_the_fitness_cut_is_kept_when_asked(best):
    problem, rollout, result = best
    chosen = choose_cut(problem, rollout, result, fps=30.0, name="t", end="planted",
                        cut="fitness")
    assert chosen.result.i_max == result.i_max and chosen.tried == 1
    assert chosen.describe()["mode"] == "fitness"


def test_the_search_ships_a_cut_no_worse_than_the_fitness_cut(best):
    problem, rollout, result = best
    kept = choose_cut(problem, rollout, result, fps=30.0, name="t", end="planted",
                      cut="fitness")
    chosen = choose_cut(problem, rollout, result, fps=30.0, name="t", end="planted")
    assert SEVERITY[chosen.motion.verdict] >= SEVERITY[kept.motion.verdict]
    if kept.motion.verdict == PHYSICS_BETTER:
        assert chosen.result.i_max == result.i_max and chosen.tried == 1
    else:
        assert chosen.tried > 1
    assert abs(chosen.result.t_max - result.t_max) <= 0.4 + 1e-9
    assert chosen.result.fitness == result.fitness  # the optimizer's score is not rewritten
    # a cut read back (as the report does) rebuilds the same clip
    again = choose_cut(problem, rollout, result, fps=30.0, name="t", end="planted",
                       at=chosen.result.i_max)
    np.testing.assert_array_equal(again.clip.qpos, chosen.clip.qpos)


def test_the_export_records_its_cut_and_the_report_rebuilds_that_clip(exported, run_dir):
    from reports.transitions import build_motion

    row = load_runs(run_dir).set_index("transition").loc["stand-crouch"].to_dict()
    row["transition"] = "stand-crouch"
    meta = json.loads((run_dir / "clips" / "stand-crouch" / "transition.json").read_text())
    cut = meta["cut"]
    assert set(cut) == {"mode", "i_max", "t_max", "fitness_i_max", "tried", "arrival_s",
                        "windup_rad"}
    assert cut["arrival_s"] == 0.0  # a still target (crouch) is not arrived on
    motion = build_motion(run_dir, row)
    assert motion.t_max == pytest.approx(cut["t_max"])
    assert motion.verdict == meta["verdict"]


def test_export_cut_fitness_from_the_command_line_keeps_the_optimizers_cut(run_dir, tmp_path):
    import shutil

    from pipeline.cli import main

    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy, ignore=shutil.ignore_patterns("clips", "report"))
    assert main(["export", str(copy), "--cut", "fitness", "--format", "glb"]) == 0
    cut = json.loads((copy / "clips" / "stand-crouch" / "transition.json").read_text())["cut"]
    assert cut["mode"] == "fitness" and cut["i_max"] == cut["fitness_i_max"] and cut["tried"] == 1


def test_export_refuses_an_unknown_cut(run_dir, capsys):
    from pipeline.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["export", str(run_dir), "--cut", "best"])
    assert exit_.value.code == 2 and "invalid choice: 'best'" in capsys.readouterr().err
