"""``bench graph`` end to end on a tiny graph (embedded Ray, 2 workers): the printed numbers and
the last JSON line, with the projection from the full manifest's evaluations; ``--full`` at the
tiny graph's own full budget: the verdict tally, and a second call that resumes."""

from __future__ import annotations

import json

import pytest

from pipeline.cli import main

GRAPH = """
name = "tiny-graph"
seed = 2
[defaults]
samples = 40
random_samples = 8
batch_size = 8
control_points = 1
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[states.walk]
clip = "walk"
at = 0.8
[[transitions]]
pairs = "all"
"""


def test_bench_graph_prints_the_projection(tmp_path, capsys):
    import ray

    if ray.is_initialized():
        pytest.skip("a Ray session is already open in this process")
    (tmp_path / "g.toml").write_text(GRAPH)
    code = main(["bench", "graph", "--manifest", str(tmp_path / "g.toml"), "--scale", "0.5",
                 "--workers", "2", "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    lines = captured.out.strip().splitlines()
    assert code == 0, captured.out[-2000:] + captured.err[-2000:]
    result = json.loads(lines[-1])
    assert result["transitions"] == 6 and result["evaluations"] == 6 * 20
    assert result["full_evaluations"] == 6 * 40
    assert 0.0 <= result["idle_share"] <= 1.0 and result["evals_per_s"] > 0
    assert result["projected_full_s"] == pytest.approx(240 / result["evals_per_s"], rel=1e-3)
    assert result["projected_full_h"] == pytest.approx(result["projected_full_s"] / 3600,
                                                       abs=1e-4)
    assert result["max_in_flight"] <= 3
    assert any(line.startswith("idle worker share") for line in lines)
    assert (tmp_path / "out" / "run" / "runs.parquet").is_file()


TALLY = ("physics_better", "mixed", "crossfade_better", "no_transition", "failed")


def test_bench_graph_full_tallies_the_verdicts_and_resumes(tmp_path, capsys):
    import ray

    from pipeline.export.graphfile import read_graph

    if ray.is_initialized():
        pytest.skip("a Ray session is already open in this process")
    (tmp_path / "g.toml").write_text(GRAPH)
    out = tmp_path / "full"
    args = ["bench", "graph", "--full", "--manifest", str(tmp_path / "g.toml"), "--workers", "2",
            "--out", str(out)]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(first) == {"transitions", *TALLY, "misses", "evals", "wall_s"}
    assert first["transitions"] == 6 and sum(first[k] for k in TALLY) == 6
    assert first["evals"] == 6 * 40 and first["wall_s"] > 0  # the full budget: 40 samples
    graph = read_graph(out)
    missed = [c["name"] for t in graph["transitions"] for c in t["checks"] if not c["ok"]]
    assert first["misses"] == {name: missed.count(name) for name in set(missed)}
    assert sum(t["shipped"] == "crossfade" for t in graph["transitions"]) == \
        first["crossfade_better"] + first["no_transition"]
    assert main(args) == 0  # the same command again: every run is kept, nothing runs twice
    lines = capsys.readouterr().out.strip().splitlines()
    second = json.loads(lines[-1])
    assert any("0 done, 6 already done" in line for line in lines)
    assert {k: v for k, v in second.items() if k != "wall_s"} == \
        {k: v for k, v in first.items() if k != "wall_s"}
