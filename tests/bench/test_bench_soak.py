"""``bench soak``: the interruption plan, the store comparison, and (``--runslow``) a tiny graph
interrupted once of each kind and resumed to the uninterrupted store."""

from __future__ import annotations

import json
import shutil

import pytest

from pipeline.bench.soak import KINDS, same_store, schedule
from pipeline.cli import main

GRAPH = """
name = "soak"
seed = 21
[defaults]
samples = 96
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


def test_the_plan_takes_every_kind_in_turn_at_distinct_moments_of_the_graphs_progress():
    plan = schedule(5, seed=3, runs=8)
    kinds, counts = [k for k, _ in plan], [c for _, c in plan]
    assert len(plan) == 5 and set(kinds[:3]) == set(KINDS) and set(kinds[3:]) < set(KINDS)
    assert counts == sorted(set(counts)) and 1 <= counts[0] and counts[-1] <= 7
    assert schedule(5, seed=3, runs=8) == plan != schedule(5, seed=4, runs=8)
    assert [c for _, c in schedule(3, seed=0, runs=4)] == [1, 2, 3]


def test_the_plan_keeps_a_run_per_worker_to_come_where_the_graph_allows():
    assert all(c <= 53 for _, c in schedule(5, seed=0, runs=56, spare=2))
    assert [c for _, c in schedule(3, seed=1, runs=6, spare=2)] == [1, 2, 3]
    assert [c for _, c in schedule(3, seed=1, runs=5, spare=2)] == [1, 2, 3]  # none to spare


def test_a_plan_needs_a_run_left_after_its_last_interruption():
    with pytest.raises(ValueError, match="at least 6 runs, this one has 5"):
        schedule(5, seed=0, runs=5)


def test_finished_runs_counts_best_files_not_temporary_ones(tmp_path):
    from pipeline.bench.soak import finished_runs

    assert finished_runs(tmp_path) == 0
    (tmp_path / "best").mkdir()
    for name in ("a.npy", "b.npy", ".b.npy.tmp", ".c.npy"):
        (tmp_path / "best" / name).write_bytes(b"")
    assert finished_runs(tmp_path) == 2


def test_same_store_ignores_wall_clocks_and_sees_any_other_difference(build_run_dir,
                                                                      tiny_manifest, tmp_path):
    import pyarrow.parquet as pq

    a = build_run_dir(tiny_manifest, tmp_path / "a")
    b = build_run_dir(tiny_manifest, tmp_path / "b")  # other wall times, same results
    assert same_store(a, b)
    runs = pq.read_table(b / "runs.parquet").to_pandas()
    runs.loc[0, "best_fitness"] += 1e-12
    runs.to_parquet(b / "runs.parquet")
    assert not same_store(a, b)
    shutil.rmtree(b / "curves")
    assert not same_store(a, b)


@pytest.mark.slow  # five embedded Ray sessions one after the other: a few minutes
def test_a_tiny_graph_survives_one_interruption_of_each_kind(tmp_path, capsys):
    manifest = tmp_path / "soak.toml"
    manifest.write_text(GRAPH)
    code = main(["bench", "soak", "--manifest", str(manifest), "--scale", "1",
                 "--interruptions", "3", "--seed", "1", "--out", str(tmp_path / "soak")])
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == 0, result
    assert result["interruptions"] == result["survived"] == 3
    assert sorted(result["kinds"]) == sorted(KINDS)
    assert result["identical"] and result["completed"] and result["runs"] == 6
