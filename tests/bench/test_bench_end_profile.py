"""``bench end-profile``: the end treatment's jerk and sliding profile of an exported run."""

from __future__ import annotations

import json

import pytest

from pipeline.cli import main


@pytest.fixture(scope="module")
def exported_run(tmp_path_factory, build_run_dir, exporting_manifest_text):
    from pipeline.export import export_run

    root = tmp_path_factory.mktemp("end-profile")
    (root / "m.toml").write_text(exporting_manifest_text)
    run_dir = build_run_dir(root / "m.toml", root / "run")
    export_run(run_dir)
    return run_dir


def test_end_profile_prints_each_transition_and_its_jerk_shares(exported_run, capsys):
    assert main(["bench", "end-profile", str(exported_run), "--frames"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    result = json.loads(lines[-1])
    assert list(result) == ["stand-crouch"]
    row = result["stand-crouch"]
    assert row["end"] == "planted"  # the manifest's (the default)
    assert row["jerk_exported"] > 0 and row["jerk_ratio"] == pytest.approx(
        row["jerk_exported"] / row["jerk_unblended"], rel=1e-4)
    assert sum(row["jerk_share_exported"].values()) == pytest.approx(1.0)
    assert any(line.strip().startswith("frame") for line in lines)  # the per-frame table
    assert main(["bench", "end-profile", str(exported_run), "--end", "linear"]) == 0
    linear = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["stand-crouch"]
    assert linear["end"] == "linear" and linear["jerk_exported"] != row["jerk_exported"]


def test_not_a_run_directory_is_one_clear_error(tmp_path, capsys):
    assert main(["bench", "end-profile", str(tmp_path)]) == 2
    assert "not a run directory" in capsys.readouterr().out
