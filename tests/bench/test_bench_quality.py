"""``bench quality --quick``: the real pipeline on the eight transitions, tiny budgets (Ray)."""

import json

from pipeline.bench import quality
from pipeline.cli import main


def test_quick_bench_prints_every_transition_and_the_json_keys(tmp_path, capsys):
    out = tmp_path / "bq"
    assert main(["bench", "quality", "--quick", "--seeds", "1", "--workers", "1",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out.strip().splitlines()
    result = json.loads(text[-1])
    names = ["stand-crouch", "walk-crouch", "crouch-stand", "stand-walk", "walk-stand",
             "crouch-walk", "robot_walk-robot_idle", "cmu_walk-crouch"]
    assert list(result) == names + ["worst"]
    for name in names + ["worst"]:
        assert tuple(result[name]) == quality.KEYS
    with_clip = []
    for name in names:
        assert any(line.startswith(f"== {name}:") for line in text)
        side = out / "clips" / name / "transition.json"
        # an ok run's clip (a no_transition one ships only the crossfade: nothing to measure)
        if side.is_file() and json.loads(side.read_text())["status"] == "ok":
            with_clip.append(name)
            # measured: the exported clip ends exactly on the goal pose, and the numbers
            # that need no grounded foot are there
            assert result[name]["end_pose_error_m"] < 1e-6
            assert result[name]["penetration_m"] >= 0.0
            assert result[name]["jerk_ratio_vs_unblended"] > 0.0
        else:  # no physics clip (no ok run): nothing measured
            assert set(result[name].values()) == {None}
    assert with_clip, "no transition exported a clip: the bench measured nothing"
    assert result["worst"]["end_pose_error_m"] == max(result[n]["end_pose_error_m"]
                                                      for n in with_clip)
    assert any("verdict:" in line for line in text)
    assert (out / "clips" / "stand-crouch" / "transition.glb").is_file()  # exported as `run`
    # resumes: a second call runs nothing again and prints the same numbers
    assert main(["bench", "quality", "--quick", "--seeds", "1", "--workers", "1",
                 "--out", str(out)]) == 0
    again = capsys.readouterr().out.strip().splitlines()
    assert "0 done, 8 already done" in "\n".join(again)
    assert json.loads(again[-1]) == result


def test_bench_manifest_keeps_only_the_named_transitions():
    import pytest

    m = quality.bench_manifest(sampler="cma", seeds=2, quick=True,
                               only=("crouch-stand", "stand-crouch"))
    assert [t.name for t in m.transitions] == ["stand-crouch", "crouch-stand"]  # file order
    assert m.repeats == 2 and m.samplers == ("cma",)
    assert all(t.settings.samples == quality.QUICK["samples"] for t in m.transitions)
    with pytest.raises(ValueError, match="unknown stand-fly; bench-quality.toml has"):
        quality.bench_manifest(sampler="cma", seeds=1, quick=True, only=("stand-fly",))


def test_unknown_transition_is_one_clear_error(capsys):
    assert main(["bench", "quality", "--quick", "--transitions", "stand-fly"]) == 2
    assert "--transitions: unknown stand-fly" in capsys.readouterr().out
