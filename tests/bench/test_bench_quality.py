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
    for name in names:
        assert any(line.startswith(f"== {name}:") for line in text)
        # the exported clip ends exactly on the goal pose
        assert result[name]["end_pose_error_m"] is None or result[name]["end_pose_error_m"] < 1e-6
    assert any("verdict:" in line for line in text)
    assert (out / "clips" / "stand-crouch" / "transition.glb").is_file()  # exported as `run`
    # resumes: a second call runs nothing again and prints the same numbers
    assert main(["bench", "quality", "--quick", "--seeds", "1", "--workers", "1",
                 "--out", str(out)]) == 0
    again = capsys.readouterr().out.strip().splitlines()
    assert "0 done, 8 already done" in "\n".join(again)
    assert json.loads(again[-1]) == result
