"""``bench character`` end to end on a tiny graph of RobotExpressive's own states (embedded
Ray, 2 workers, 12 samples per run): the per-transition table, the last JSON line (seams
against the crossfade's, the round trip, the files' checks), and the refusal of a manifest
that does not export on the character."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pipeline.cli import main

ROBOT = Path(__file__).resolve().parents[2] / "examples" / "clips" / "RobotExpressive.glb"
GRAPH = f"""
name = "tiny-robot"
seed = 4
[defaults]
samples = 12
random_samples = 4
batch_size = 6
control_points = 5
[export]
skeleton = "source"
[states.idle]
clip = "{ROBOT}#Idle"
at = 1.0
[states.walk]
clip = "{ROBOT}#Walking"
at = 0.5
[[transitions]]
pairs = "all"
"""


def test_bench_character_checks_every_transition_on_the_robot(tmp_path, capsys, validator,
                                                             three_loader):
    """(The validator and three_loader fixtures install the Node tools, or skip where npm
    cannot, so the bench finds them.)"""
    import ray

    if ray.is_initialized():
        pytest.skip("a Ray session is already open in this process")
    (tmp_path / "g.toml").write_text(GRAPH)
    code = main(["bench", "character", "--manifest", str(tmp_path / "g.toml"),
                 "--workers", "2", "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    lines = captured.out.strip().splitlines()
    assert code == 0, captured.out[-2000:] + captured.err[-2000:]
    result = json.loads(lines[-1])
    assert result["transitions"] == 2
    assert any(line.startswith("idle-walk ") for line in lines)
    assert result["seams"] == 4 and result["seams_within_crossfade"] == 4
    assert result["worst_seam_over_crossfade_rad"] < 1e-5
    assert result["round_trip_free_rad"] < 1e-3 and result["round_trip_kept_rad"] < 1e-3
    assert result["validator"] == {"files": 5, "errors": 0, "warnings": 0}
    assert result["three"] == {"skinned_meshes": 4, "animations": 4, "unbound_tracks": 0,
                               "invalid": 0}
    assert result["verdicts"]["transitions"] == 2


def test_bench_character_refuses_a_graph_on_the_rig(tmp_path, capsys):
    (tmp_path / "g.toml").write_text(GRAPH.replace('skeleton = "source"', 'skeleton = "rig"'))
    assert main(["bench", "character", "--manifest", str(tmp_path / "g.toml"),
                 "--out", str(tmp_path / "out")]) == 2
    assert 'needs [export] skeleton = "source"' in capsys.readouterr().out
    assert not (tmp_path / "out").exists()
