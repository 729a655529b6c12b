"""Lazy submission on a real embedded Ray (2 workers): a chain next to independent runs keeps at
most cpus + 1 runs in flight, every chain step starts after its previous step finished, and the
store equals the one computed in this process without Ray."""

from __future__ import annotations

import pandas as pd
import pytest

from pipeline.jobs import expand
from pipeline.manifest import load_manifest
from pipeline.runner import run_manifest
from pipeline.runner.utilization import utilization, utilization_of_runs
from pipeline.runner.worker import execute_run
from pipeline.store import load_curves, load_runs

MIXED = """
name = "mixed-lazy"
seed = 5
[defaults]
samples = 16
random_samples = 4
batch_size = 8
control_points = 1
samplers = ["independent"]
repeats = 4
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[[transitions]]
from = "stand"
to = "crouch"
[[transitions]]
from = "crouch"
to = "stand"
[[schedules]]
name = "jerk"
vary = "sigma.J"
values = [200, 110, 65]
samplers = ["sequential"]
repeats = 1
transitions = ["crouch-stand"]
"""


@pytest.fixture(scope="module")
def manifest(tmp_path_factory):
    path = tmp_path_factory.mktemp("lazy") / "m.toml"
    path.write_text(MIXED)
    return load_manifest(path)


def in_process(manifest) -> pd.DataFrame:
    frames = []
    for chain in expand(manifest):
        state = None
        for job in chain.runs:
            out, state = execute_run(job, state)
            frames.append(pd.DataFrame({"run_id": job.run_id, "index": out.curves["index"],
                                        "fitness": out.curves["fitness"]}))
    return pd.concat(frames).sort_values(["run_id", "index"]).reset_index(drop=True)


def test_lazy_run_on_ray(manifest, tmp_path):
    from pipeline.runner.cluster import ray_session

    with ray_session(workers=2):
        summary = run_manifest(manifest, tmp_path / "run")
    assert (summary.runs_done, summary.runs_failed) == (7, 0)
    assert summary.cluster_cpus == 2 and 1 <= summary.max_in_flight <= 3
    assert len(summary.spans) == 7
    runs = load_runs(tmp_path / "run").set_index("run_id")
    chained = runs[runs["previous_run_id"] != ""]
    assert len(chained) == 2
    for run_id, row in chained.iterrows():
        assert row["started_at"] >= runs.loc[row["previous_run_id"], "finished_at"]
    u = utilization_of_runs(runs.reset_index())
    assert u.runs == 7 and u.cpus == 2
    assert u.idle_share == pytest.approx(utilization(summary.spans, 2).idle_share, abs=1e-3)
    got = load_curves(tmp_path / "run")[["run_id", "index", "fitness"]]
    got = got.sort_values(["run_id", "index"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(got, in_process(manifest), check_dtype=False)


def test_run_prints_its_projected_time_before_it_starts(manifest):
    import argparse
    import io

    from rich.console import Console

    from pipeline.commands.run import _print_projection

    buf = io.StringIO()
    args = argparse.Namespace(workers=2, address=None)
    _print_projection(manifest, args, Console(file=buf, width=200))
    line = buf.getvalue()
    assert line.startswith("projected: 112 evaluations x ") and "on 2 worker(s)" in line
    buf = io.StringIO()
    _print_projection(manifest, argparse.Namespace(workers=None, address="h:1"),
                      Console(file=buf, width=200))
    assert "divided by the cluster's CPUs" in buf.getvalue()
