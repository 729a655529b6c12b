"""``--scale`` split into its two parts: ``--budget-scale`` (samples per run) and ``--repeats``
(keeping the budget per run), with ``--scale`` itself and its run ids unchanged."""

from __future__ import annotations

import pytest

from pipeline.cli import main
from pipeline.commands.scale_args import scale_flags, scale_suffix
from pipeline.errors import ManifestError
from pipeline.jobs import expand
from pipeline.manifest import load_manifest
from pipeline.paths import manifests_dir

CASE3 = manifests_dir() / "thesis" / "case3.toml"


def _ids(manifest) -> list[str]:
    return [r.run_id for c in expand(manifest) for r in c.runs]


def test_repeats_keep_the_budget_per_run_and_the_ids_of_the_kept_repeats():
    full, two = load_manifest(CASE3), load_manifest(CASE3, repeats=2)
    s = two.transitions[0].settings
    assert (s.samples, s.random_samples) == (4000, 250)
    assert [x.repeats for x in two.schedules] == [2] and two.repeats_set == 2
    assert len(_ids(two)) == 2 * 2 * 5
    kept = {r.run_id for c in expand(full) for r in c.runs if r.repeat < 2}
    assert set(_ids(two)) == kept


def test_scale_is_its_two_parts_together_with_the_same_run_ids():
    scaled = load_manifest(CASE3, scale=0.25)
    parts = load_manifest(CASE3, budget_scale=0.25, repeats=scaled.schedules[0].repeats)
    assert scaled.transitions[0].settings == parts.transitions[0].settings
    assert (scaled.transitions[0].settings.samples, scaled.schedules[0].repeats) == (1000, 4)
    assert _ids(scaled) == _ids(parts)
    only_budget = load_manifest(CASE3, budget_scale=0.25)
    assert only_budget.schedules[0].repeats == 15
    assert (only_budget.scale, only_budget.budget_scale, only_budget.repeats_set) == (1, 0.25, 0)


def test_bad_sizes_are_one_error_naming_the_flag():
    for kwargs, flag in (({"repeats": 0}, "--repeats"), ({"repeats": 2.5}, "--repeats"),
                         ({"budget_scale": 0}, "--budget-scale"),
                         ({"budget_scale": float("nan")}, "--budget-scale")):
        with pytest.raises(ManifestError, match=flag):
            load_manifest(CASE3, **kwargs)


def test_default_directory_names_and_repair_flags():
    assert scale_suffix(load_manifest(CASE3)) == ""
    assert scale_suffix(load_manifest(CASE3, scale=0.1)) == "-x0.1"  # as before the split
    assert scale_suffix(load_manifest(CASE3, budget_scale=0.5, repeats=2)) == "-b0.5-r2"
    assert scale_flags({"scale": 1.0}) == ""
    assert scale_flags({"scale": 0.1, "budget_scale": 0.5, "repeats": 2}) == \
        " --scale 0.1 --budget-scale 0.5 --repeats 2"


def test_validate_takes_the_two_parts(capsys):
    assert main(["validate", str(CASE3), "--repeats", "2", "--no-calibrate"]) == 0
    out = capsys.readouterr().out
    assert "x 2 repeat(s)" in out and "evaluations  80,000" in out
    assert main(["validate", str(CASE3), "--budget-scale", "0.5", "--repeats", "3",
                 "--no-calibrate"]) == 0
    assert "evaluations  60,000" in capsys.readouterr().out
