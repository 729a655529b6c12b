"""``bench moving``: one transition optimized in process, through a manifest (tiny budgets)."""

from __future__ import annotations

import json

from pipeline import defaults as policy
from pipeline.bench import moving
from pipeline.cli import main
from pipeline.manifest import load_manifest


def _last_json(capsys) -> dict:
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_moving_bench_runs_the_manifest_it_writes_and_remeasures_the_same(tmp_path, capsys):
    out = tmp_path / "bm"
    argv = ["bench", "moving", "--from", "walk@0.8", "--to", "crouch", "-K", "2",
            "--samples", "8", "--seeds", "1,2", "--sigma", "R=off", "--out", str(out)]
    assert main(argv) == 0
    result = _last_json(capsys)
    assert result["transition"] == "walk-crouch" and result["samples"] == 8
    assert list(result["seeds"]) == ["1", "2"]
    for row in result["seeds"].values():
        assert tuple(row) == moving.KEYS
        assert row["f"] >= 0.0 and row["duration"] > 0.0 and row["end_pose_error"] is not None
    assert sorted(p.name for p in out.glob("best-*.npy")) == ["best-1.npy", "best-2.npy"]
    # what ran is the manifest's resolution: out of a walk, the policy's "auto" settings
    tr = load_manifest(out / "manifest.toml").transitions[0]
    auto = policy.DEFAULTS[policy.OUT_OF_MOTION]
    assert tr.settings.moving and tr.settings.balance == auto.balance
    assert tr.settings.sigmas.J == auto.sigmas.J and tr.settings.sigmas.R == float("inf")
    # --remeasure reads the saved vectors back: the same numbers
    assert main(argv + ["--remeasure"]) == 0
    assert _last_json(capsys) == result


def test_bad_options_are_one_clear_error_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "never"
    base = ["bench", "moving", "--samples", "8", "--seeds", "1", "--out", str(out)]
    assert main(base + ["--sigma", "Q=1"]) == 2
    assert "sigma.Q: unknown key" in capsys.readouterr().out
    assert main(base + ["--from", "walk@soon"]) == 2
    assert "--from/--to: expected CLIP[@T]" in capsys.readouterr().out
    assert main(base + ["--remeasure"]) == 2
    assert "does not exist" in capsys.readouterr().out
    assert not (out / "best-1.npy").exists()


def test_top_level_help_lists_every_bench(capsys):
    from pipeline.commands.bench import BENCHMARKS

    try:
        main(["--help"])
    except SystemExit:
        pass
    text = " ".join(capsys.readouterr().out.split())
    for name in BENCHMARKS:
        assert name in text
    assert "moving" in BENCHMARKS and "end-profile" in BENCHMARKS
