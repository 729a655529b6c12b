"""The front door's bounds from the allowed side: the largest allowed values validate and run,
an allowed obstacle overlap is a warning, and a run directory whose metadata is lost is still
recognised. (Every refusal is a case of the bad-input corpus, ``test_bad_inputs.py``.)"""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.errors import StoreError
from pipeline.jobs import expand
from pipeline.limits import (
    MAX_BATCH_SIZE, MAX_CONTROL_POINTS, MAX_EVALUATIONS, MAX_REPEATS, MAX_RUNS, MAX_SAMPLES,
    MAX_SCHEDULE_VALUES,
)
from pipeline.manifest import dumps_toml, load_manifest, to_dict
from pipeline.manifest.totals import run_counts
from pipeline.store import RunStore

BASE = """name = "edge"
[defaults]
samples = {samples}
random_samples = 8
batch_size = {batch}
control_points = {k}
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[[transitions]]
from = "stand"
to = "crouch"
"""


def test_the_largest_allowed_values_validate(tmp_path):
    values = ", ".join(str(v + 1) for v in range(MAX_SCHEDULE_VALUES))
    path = tmp_path / "m.toml"
    samples = MAX_EVALUATIONS // MAX_RUNS  # both totals at their limits
    path.write_text(BASE.format(samples=samples, batch=MAX_BATCH_SIZE, k=MAX_CONTROL_POINTS)
                    + f'[[schedules]]\nname = "s"\nvary = "sigma.J"\nvalues = [{values}]\n'
                    f'samplers = ["independent"]\nrepeats = {MAX_RUNS // MAX_SCHEDULE_VALUES}\n')
    manifest = load_manifest(path)
    assert run_counts(manifest) == (MAX_RUNS, MAX_EVALUATIONS)
    assert MAX_RUNS // MAX_SCHEDULE_VALUES <= MAX_REPEATS and samples <= MAX_SAMPLES


def test_the_largest_samples_validate(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(BASE.format(samples=MAX_SAMPLES, batch=MAX_BATCH_SIZE, k=MAX_CONTROL_POINTS))
    assert load_manifest(path).transitions[0].settings.samples == MAX_SAMPLES


def test_run_counts_match_the_expansion(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(BASE.format(samples=24, batch=8, k=2)
                    + '[defaults.sigma]\nJ = 50\n'
                    + '[[transitions]]\nfrom = "crouch"\nto = "stand"\n'
                    + '[[schedules]]\nname = "s"\nvary = "heading"\nvalues = [0, 10, 20]\n'
                    'samplers = ["sequential", "cma"]\nrepeats = 2\ntransitions = ["stand-crouch"]\n')
    manifest = load_manifest(path)
    runs = [r for c in expand(manifest) for r in c.runs]
    assert run_counts(manifest) == (len(runs), sum(r.settings.samples for r in runs)) == (13, 312)


def test_the_largest_k_evaluates(tmp_path):
    """K = 20 (the limit): the initial guess simulates 20 x 0.25 s and scores normally."""
    from pipeline.manifest.specs import base_spec
    from pipeline.motion import build_problem

    path = tmp_path / "m.toml"
    path.write_text(BASE.format(samples=24, batch=8, k=MAX_CONTROL_POINTS))
    manifest = load_manifest(path)
    problem = build_problem(base_spec(manifest, manifest.transitions[0]))
    result = problem.evaluate(problem.initial_guess())
    assert problem.dim == 34 * MAX_CONTROL_POINTS and result.status == "ok"
    assert 0.0 <= result.fitness <= 1.0 and np.isfinite(result.mu_J)


def test_an_allowed_start_overlap_is_a_warning_and_round_trips(tmp_path, capsys):
    path = tmp_path / "m.toml"
    path.write_text(BASE.format(samples=24, batch=8, k=2)
                    + '[environment]\nallow_start_overlap = "a push from behind"\n'
                    + '[[environment.boxes]]\npos = [0.0, 0.0, 0.5]\nsize = [0.2, 0.2, 0.2]\n')
    assert main(["validate", str(path), "--no-calibrate"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("warning: ") and "environment.boxes[0]" in err[0]
    manifest = load_manifest(path)
    assert manifest.allow_start_overlap == "a push from behind" and len(manifest.warnings) == 1
    again = tmp_path / "resolved.toml"
    again.write_text(dumps_toml(to_dict(manifest)))
    assert load_manifest(again).allow_start_overlap == manifest.allow_start_overlap


def test_a_box_clear_of_the_start_pose_is_accepted(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(BASE.format(samples=24, batch=8, k=2)
                    + '[[environment.boxes]]\npos = [0.9, 0.0, 0.5]\nsize = [0.1, 0.6, 0.5]\n')
    assert load_manifest(path).warnings == ()


def test_a_directory_whose_metadata_is_lost_is_recognised_by_its_run_ids(tmp_path):
    from pipeline.store import RUNS_SCHEMA

    store = RunStore(tmp_path / "r")
    store.prepare("fp", "", {})
    row = {f.name: None for f in RUNS_SCHEMA}
    row.update(run_order=0, run_id="a", schedule="s", sampler="x", status="ok")
    store.record_run(row)
    for name in ("versions.json", "manifest.resolved.toml"):
        (tmp_path / "r" / name).unlink()
    assert RunStore(tmp_path / "r").check("fp", run_ids={"a", "b"}) is True
    with pytest.raises(StoreError, match="not a run directory"):
        RunStore(tmp_path / "r").check("fp", run_ids={"b"})
