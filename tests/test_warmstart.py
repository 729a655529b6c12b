"""Warm re-tuning (docs/manifest.md, re-tuning): a transition whose goals changed starts from the
last sampler state of its earlier run in the same run directory; the sampler side without Ray, then
the real pipeline on an embedded Ray with tiny budgets."""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from pipeline.cli import main
from pipeline.errors import ConfigError, StoreError
from pipeline.jobs import all_runs, expand, spec_from_json
from pipeline.manifest import load_manifest
from pipeline.runner import run_manifest
from pipeline.samplers import SamplerConfig, make_sampler, optimize
from pipeline.samplers.landscapes import landscape_schedule
from pipeline.samplers.warm import warm_sampler
from pipeline.store import WALL_COLUMNS, file_digest, load_curves, load_runs

RETUNE = """
name = "retune"
seed = 9
[defaults]
samples = 24
random_samples = 8
batch_size = 8
control_points = {k}
samplers = ["{sampler}"]
repeats = {repeats}
{warm}
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[[transitions]]
from = "stand"
to = "crouch"
footsteps = 1
sigma = {{ J = {sigma_j} }}
"""


SCHEDULE = """
[[schedules]]
name = "jerk"
vary = "sigma.J"
values = [200, 100]
samplers = ["sequential"]
repeats = 3
transitions = ["stand-crouch"]
"""


# ----------------------------------------------------------------------------- the sampler side

def _ran(name: str, problem, budget: int = 40):
    s = make_sampler(name, problem.dim, seed=3, config=SamplerConfig(n_random=8, batch_size=8))
    s.begin_run(problem.initial_guess())
    optimize(problem, s, budget, batch_size=8)
    return s


def test_a_warm_sequential_sampler_carries_its_samples_stale_with_the_new_config():
    first, second = landscape_schedule(6, 2, seed=2)
    old = _ran("sequential", first)
    config = SamplerConfig(n_random=3, batch_size=4)
    s = warm_sampler(old.state_arrays(), name="sequential", dim=6, config=config)
    assert s.config == config
    s.begin_run(second.initial_guess())
    assert s.stale.all() and len(s.stale) == old.tree.n_samples
    r = optimize(second, s, 24, batch_size=4)
    assert list(r.kind[:4]) == ["initial", "random", "random", "random"]
    assert "reeval" in set(r.kind), "stale samples are re-evaluated when chosen"


def test_a_warm_cma_sampler_starts_from_the_earlier_distribution():
    first, second = landscape_schedule(6, 2, seed=5)
    old = _ran("cma-warm", first)
    mean, sigma, cov = old.xfavorite, old.sigma, np.array(old._es.sm.C)
    s = warm_sampler(old.state_arrays(), name="cma-warm", dim=6,
                     config=SamplerConfig(n_random=8, batch_size=8))
    s.begin_run(second.initial_guess())
    start = s.run_start
    np.testing.assert_array_equal(start.centre, mean)
    assert start.sigma == sigma
    np.testing.assert_array_equal(start.cov, cov)
    X, kinds = s.ask(2)
    assert kinds == ["reeval", "initial"]
    np.testing.assert_array_equal(X[0], old.best_x)


def test_a_warm_start_from_another_sampler_or_dimension_is_refused():
    first, _ = landscape_schedule(6, 2, seed=2)
    state = _ran("sequential", first).state_arrays()
    with pytest.raises(ConfigError, match="needs a 'cma-warm' state, got a 'sequential'"):
        warm_sampler(state, name="cma-warm", dim=6, config=SamplerConfig())
    with pytest.raises(ConfigError, match="dimension D = 7, got D = 6"):
        warm_sampler(state, name="sequential", dim=7, config=SamplerConfig())


# ----------------------------------------------------------------------------- the pipeline

@pytest.fixture(scope="module")
def ray_embedded():
    from pipeline.runner.cluster import ray_session

    with ray_session(workers=2) as cpus:
        yield cpus


def _write(tmp_path, name: str, *, sigma_j=200, sampler="sequential", repeats=1, warm="",
           k=2):
    path = tmp_path / f"{name}.toml"
    path.write_text(RETUNE.format(sigma_j=sigma_j, sampler=sampler, repeats=repeats,
                                  warm=warm, k=k))
    return load_manifest(path)


def _comparable(out):
    runs = load_runs(out)
    runs = runs.drop(columns=[c for c in WALL_COLUMNS if c in runs])
    curves = load_curves(out).drop(columns=["wall_time"])
    return runs.reset_index(drop=True), curves.reset_index(drop=True)


@pytest.fixture(scope="module")
def retuned(ray_embedded, tmp_path_factory):
    """A finished sigma_J = 200 run (2 repeats), then sigma_J = 65 re-run warm into a copy."""
    tmp = tmp_path_factory.mktemp("retune")
    base = tmp / "base"
    assert run_manifest(_write(tmp, "a", repeats=2), base).runs_done == 2
    warm = tmp / "warm"
    shutil.copytree(base, warm)
    assert run_manifest(_write(tmp, "b", sigma_j=65, repeats=2), warm).runs_done == 2
    return tmp, base, warm


def test_a_retuned_transition_starts_from_its_earlier_state(retuned):
    tmp, base, warm = retuned
    old, new = load_runs(base), load_runs(warm)
    assert list(new.warm_from) == list(old.run_id), "each repeat from its own earlier run"
    assert (new.previous_run_id == "").all() and (new.sigma_J == 65).all()
    cold_ids = {j.run_id for j in all_runs(expand(_write(tmp, "b", sigma_j=65, repeats=2)))}
    assert not cold_ids & set(new.run_id), "the warm start is part of the run ids"
    curves = load_curves(warm)
    assert "reeval" in set(curves.kind), "the carried samples are re-evaluated"
    retired = pq.read_table(warm / "retired.parquet").to_pandas()
    assert set(retired.run_id) == set(old.run_id)


def test_the_same_directory_and_manifest_give_the_same_rows(retuned, tmp_path):
    tmp, base, warm = retuned
    again = tmp_path / "again"
    shutil.copytree(base, again)
    def stop_after_one(p):
        if p.runs_done >= 1:
            raise KeyboardInterrupt

    b = _write(tmp, "b", sigma_j=65, repeats=2)
    assert run_manifest(b, again, progress_fn=stop_after_one).interrupted
    run_manifest(b, again)  # the resume repeats the warm starts recorded in library.json
    want, got = _comparable(warm), _comparable(again)
    pd.testing.assert_frame_equal(got[0], want[0])
    pd.testing.assert_frame_equal(got[1], want[1])
    assert run_manifest(b, warm).runs_done == 0


def test_warm_start_false_reruns_cold(retuned, tmp_path):
    tmp, base, _ = retuned
    out = tmp_path / "cold"
    shutil.copytree(base, out)
    b = _write(tmp, "bcold", sigma_j=65, repeats=2, warm="warm_start = false")
    assert run_manifest(b, out).runs_done == 2
    new = load_runs(out)
    assert (new.warm_from == "").all()
    assert set(new.run_id) == {j.run_id for j in all_runs(expand(b))}, "a cold run's ids"


def test_cma_warm_reevaluates_the_earlier_best_first(ray_embedded, tmp_path):
    from pipeline.motion import build_problem

    base = tmp_path / "run"
    run_manifest(_write(tmp_path, "a", sampler="cma-warm"), base)
    (old,) = load_runs(base).itertuples()
    run_manifest(_write(tmp_path, "b", sampler="cma-warm", sigma_j=65), base)
    (new,) = load_runs(base).itertuples()
    assert new.warm_from == old.run_id
    first = load_curves(base, run_ids=[new.run_id]).iloc[0]
    x = np.load(base / old.best_path)
    assert old.best_index > 0 and first.kind == "reeval", "the earlier best beat its initial guess"
    (again,) = build_problem(spec_from_json(new.spec_json)).evaluate_batch(x[None])
    assert first.fitness == again.fitness, "the earlier best, scored under the new goals"


def test_a_new_problem_starts_cold_and_validate_says_why(ray_embedded, tmp_path, capsys):
    out = tmp_path / "run"
    run_manifest(_write(tmp_path, "a"), out)
    path = tmp_path / "k2.toml"
    path.write_text(RETUNE.format(sigma_j=65, sampler="sequential", repeats=1, warm="", k=3))
    assert main(["validate", str(path), "--out", str(out), "--no-calibrate"]) == 0
    text = capsys.readouterr().out
    assert "cold       stand-crouch single/sequential #0: control_points changed" in text
    path.write_text(RETUNE.format(sigma_j=65, sampler="sequential", repeats=1, warm="", k=2))
    assert main(["validate", str(path), "--out", str(out), "--no-calibrate"]) == 0
    text = capsys.readouterr().out
    assert "warm       stand-crouch single/sequential #0 <- run" in text
    assert "sigmas.J 200 -> 65" in text


def test_a_warm_start_from_a_state_of_another_dimension_is_one_clear_error(ray_embedded,
                                                                          tmp_path, capsys):
    out = tmp_path / "run"
    run_manifest(_write(tmp_path, "a"), out)
    (row,) = load_runs(out).itertuples()
    # the checkpoint replaced by a sampler state of D = 34 (K = 1), as by a hand edit
    foreign = make_sampler("sequential", 34, seed=1, config=SamplerConfig())
    foreign.begin_run(np.full(34, 0.5))
    arrays = foreign.state_arrays()
    np.savez(out / row.checkpoint_path, **arrays)
    b = _write(tmp_path, "b", sigma_j=65)
    with pytest.raises(StoreError, match=r"step-0\.npz: the sampler state run .* cannot be read "
                                         r"\(ValueError: its size or CRC-32 differs"):
        run_manifest(b, out)  # the size and CRC-32 runs.parquet recorded give it away
    # a thorough hand edit: the recorded size and CRC-32 made to match the foreign state
    _set_digest(out, row.run_id, file_digest(out / row.checkpoint_path))
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    with pytest.raises(StoreError, match=r"step-0\.npz: a state of sampler 'sequential' with "
                                         r"D = 34.*D = 68"):
        run_manifest(b, out)
    assert main(["validate", str(tmp_path / "b.toml"), "--out", str(out),
                 "--no-calibrate"]) == 2
    assert "D = 34" in capsys.readouterr().err
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before, "nothing written"


def _set_digest(out, run_id: str, digest: tuple[int, int]) -> None:
    import pyarrow as pa

    from pipeline.store import RUNS_SCHEMA

    rows = pq.read_table(out / "runs.parquet").to_pylist()
    for r in rows:
        if r["run_id"] == run_id:
            r["checkpoint_bytes"], r["checkpoint_crc32"] = digest
    pq.write_table(pa.Table.from_pylist(rows, schema=RUNS_SCHEMA), out / "runs.parquet")


def test_a_warm_start_from_a_run_of_another_rig_is_one_clear_error(ray_embedded, tmp_path):
    import pyarrow as pa

    from pipeline.store import RUNS_SCHEMA

    out = tmp_path / "run"
    run_manifest(_write(tmp_path, "a"), out)
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    rows[0]["spec_json"] = rows[0]["spec_json"].replace('"humanoid30"', '"humanoid31"')
    pq.write_table(pa.Table.from_pylist(rows, schema=RUNS_SCHEMA), out / "runs.parquet")
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    with pytest.raises(StoreError, match="a run of rig 'humanoid31', this library's rig is "
                                         "'humanoid30'"):
        run_manifest(_write(tmp_path, "b", sigma_j=65), out)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before, "nothing written"


def test_a_warm_chain_stays_kept_after_its_source_is_pruned(retuned, tmp_path):
    tmp, _, warm = retuned
    out = tmp_path / "pruned"
    shutil.copytree(warm, out)
    b = _write(tmp, "b", sigma_j=65, repeats=2)
    before = load_runs(out)
    assert run_manifest(b, out, prune=True).runs_done == 0
    assert pq.read_table(out / "retired.parquet").num_rows == 0, "the sources are gone"
    again = run_manifest(b, out)
    assert again.runs_done == 0, "the warm chains are still this manifest's runs"
    pd.testing.assert_frame_equal(load_runs(out), before)


def test_the_lazy_scheduler_hands_the_warm_state_to_step_0_of_warm_chains(ray_embedded,
                                                                         tmp_path):
    """Three 2-step chains on 2 CPUs (the driver holds runs back and submits successors),
    re-tuned (footsteps 1 -> 2): each new chain's step 0 starts from the state its earlier
    chain's last step ended with, through the real driver."""
    def scheduled(name: str, footsteps: int):
        path = tmp_path / f"{name}.toml"
        text = RETUNE.format(sigma_j=200, sampler="sequential", repeats=1, warm="", k=2)
        path.write_text(text.replace("footsteps = 1", f"footsteps = {footsteps}") + SCHEDULE)
        return load_manifest(path)

    out = tmp_path / "run"
    assert run_manifest(scheduled("a", 1), out).runs_done == 6
    old = load_runs(out)
    summary = run_manifest(scheduled("b", 2), out)
    assert (summary.runs_done, summary.runs_failed) == (6, 0)
    assert summary.max_in_flight <= ray_embedded + 1, "submitted lazily"
    new = load_runs(out)
    first, second = new[new.step == 0], new[new.step == 1]
    sources = old[old.step == 1].sort_values("repeat").run_id
    assert list(first.sort_values("repeat").warm_from) == list(sources)
    assert (second.warm_from == "").all()
    assert set(second.previous_run_id) == set(first.run_id), "step 1 continues step 0"
    def reevaluated(runs, run_ids):
        curves = load_curves(runs, run_ids=list(run_ids))
        return curves.groupby("run_id").kind.apply(lambda k: bool((k == "reeval").any()))
    assert reevaluated(out, first.run_id).all(), "each warm step 0 re-evaluates stale samples"
    assert not reevaluated(out, old[old.step == 0].run_id).any(), "a cold step 0 has none"
