"""Worker side and resume planning, without Ray: determinism, chaining, failures, plan()."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from pipeline.jobs import expand
from pipeline.manifest import load_manifest
from pipeline.motion.run_status import COMPLETED
from pipeline.paths import builtin_clips_dir
from pipeline.runner.plan import plan
from pipeline.runner.records import curve_columns, run_row
from pipeline.runner.worker import execute_run
from pipeline.store import RUNS_SCHEMA


@pytest.fixture
def tiny_chains(tmp_path, tiny_manifest_text):
    """Chains of the shared tiny manifest, its crouch state taken from clip ``crouch``."""
    def make(crouch: str = "crouch"):
        path = tmp_path / "tiny.toml"
        path.write_text(tiny_manifest_text.replace(
            '[states.crouch]\nclip = "crouch"', f'[states.crouch]\nclip = "{crouch}"'))
        return expand(load_manifest(path))
    return make


def run_chain(chain):
    outs, state = [], None
    for job in chain.runs:
        out, state = execute_run(job, state)
        outs.append(out)
    return outs


def test_runs_are_deterministic_and_chain(tiny_chains):
    seq = tiny_chains()[0]
    a, b = run_chain(seq), run_chain(seq)
    for x, y in zip(a, b):
        assert x.status in COMPLETED and x.evaluations == 24
        assert np.array_equal(x.curves["fitness"], y.curves["fitness"])
        assert list(x.curves["kind"]) == list(y.curves["kind"])
    kinds = list(a[1].curves["kind"])
    assert kinds[0] == "initial" and "reeval" in kinds, "step 1 re-evaluates carried samples"


def test_rows_fit_the_store_schema(tiny_chains):
    job = tiny_chains()[0].runs[0]
    out, _ = execute_run(job, None)
    row = run_row(job, out, best_path="best/x.npy", checkpoint_path="", cluster_cpus=2)
    assert set(row) == set(RUNS_SCHEMA.names)
    cols = curve_columns(job, out)
    assert len(cols["fitness"]) == 24 and cols["best_so_far"][-1] == out.best["fitness"]
    assert out.eval_cpu_s <= out.cpu_s


def test_failures_become_failed_outcomes(tmp_path, tiny_chains):
    shutil.copy(builtin_clips_dir() / "crouch.toml", tmp_path / "gone.toml")
    seq = tiny_chains("gone.toml")[0]  # valid when the manifest was read ...
    (tmp_path / "gone.toml").write_text("keys = 3\n")  # ... broken when the worker loads it
    out, state = execute_run(seq.runs[0], None)
    assert out.status == "failed" and "gone.toml" in out.reason and state is None
    out, _ = execute_run(tiny_chains()[0].runs[1], None)
    assert out.status == "failed" and "did not finish" in out.reason


def test_real_problem_run(tiny_chains):
    job = tiny_chains()[1].runs[0]  # independent, sigma J 200
    out, state = execute_run(job, None)
    assert out.status in COMPLETED, out.reason
    assert out.dim == 68 and out.evaluations == 24 and state is None
    assert 0 < out.best["fitness"] <= 1 and out.best_x.shape == (68,)
    assert out.eval_cpu_s > 0.5 * out.cpu_s


@pytest.mark.parametrize("done, ckpt, expect", [
    ({}, set(), [(0, None, False), (1, 0, False), (2, None, False), (3, None, False)]),
    ({0}, {0}, [(1, None, True), (2, None, False), (3, None, False)]),
    ({0}, set(), [(0, None, False), (1, 0, False), (2, None, False), (3, None, False)]),
    ({0, 1, 3}, {0, 1}, [(2, None, False)]),
])
def test_plan_resumes_from_checkpoints(done, ckpt, expect, tiny_chains):
    chains = tiny_chains()
    runs = [r for c in chains for r in c.runs]
    finished = {runs[i].run_id: {"status": "ok"} for i in done}

    def read(chain_id, step):
        hit = any(r.chain_id == chain_id and r.step == step and i in ckpt
                  for i, r in enumerate(runs))
        return {"x": np.zeros(1)} if hit else None

    items = plan(chains, finished, read)
    got = [(runs.index(it.job), it.after, it.state is not None) for it in items]
    assert got == expect


def test_a_no_transition_run_is_finished_and_a_failed_one_is_not(tiny_chains):
    chains = tiny_chains()
    runs = [r for c in chains for r in c.runs]
    finished = {runs[0].run_id: {"status": "no_transition"}, runs[2].run_id: {"status": "failed"}}
    items = plan(chains, finished, lambda chain_id, step: {"x": np.zeros(1)})
    assert [runs.index(it.job) for it in items] == [1, 2, 3]


def test_a_run_no_better_than_the_hard_cut_is_no_transition_and_keeps_its_state(tiny_chains):
    """24 samples on stand -> crouch at sigma J 20 find nothing above the hard cut: the run is
    labelled so, with the reason, and still hands its sampler state to the chain."""
    from pipeline.runner.worker import problem_for

    job = tiny_chains()[0].runs[1]
    first, state = execute_run(tiny_chains()[0].runs[0], None)
    out, state = execute_run(job, state)
    hard = problem_for(job.spec).hard_cut().fitness
    assert out.best["fitness"] <= hard
    assert out.status == "no_transition" and "not above the hard cut's" in out.reason
    assert f"{hard:.3g}" in out.reason
    assert state is not None and out.best_x is not None and out.evaluations == 24


def test_progress_counts_running_evaluations_as_done():
    from pipeline.runner.progress import ProgressTracker

    tracker = ProgressTracker(runs_total=2, evals_total=100)
    tracker.finished(planned=50, evaluations=50, failed=False)
    p = tracker.snapshot(in_flight=20)
    assert (p.runs_done, p.evals_done, p.evals_total) == (1, 70, 100)
    assert p.evals_per_s > 0 and p.eta_s == pytest.approx(30 / p.evals_per_s)
    assert tracker.snapshot().evals_done == 50, "in-flight counts are not kept"
