"""Expansion of a manifest into chains and runs: counts, ids, seeds, specs."""

from __future__ import annotations

import math

from pipeline.jobs import derive_seed, expand, spec_from_json, spec_to_json, summarize
from pipeline.manifest import load_manifest
from test_manifest import BASE, write


def test_expansion_counts_and_chaining(tmp_path):
    chains = expand(load_manifest(write(tmp_path, BASE)), "1")
    s = summarize(chains)
    assert (s.transitions, s.chains, s.runs, s.evaluations) == (1, 4, 8, 800)
    seq = [c for c in chains if c.runs[0].sampler == "sequential"]
    ind = [c for c in chains if c.runs[0].sampler == "independent"]
    assert all(c.chained for c in seq) and not any(c.chained for c in ind)
    assert seq[0].runs[1].previous == seq[0].runs[0].run_id
    assert ind[0].runs[1].previous == ""
    assert [r.spec.sigmas.J for r in seq[0].runs] == [200.0, 20.0]
    assert [r.order for c in chains for r in c.runs] == list(range(8))


def test_unscheduled_transition_is_one_run_per_default_sampler(tmp_path):
    text = BASE.split("[[schedules]]")[0].replace("sigma =", 'samplers = ["cma", "random"]\nsigma =')
    chains = expand(load_manifest(write(tmp_path, text)), "1")
    assert [(c.runs[0].schedule, c.runs[0].sampler, len(c.runs)) for c in chains] == \
        [("single", "cma", 1), ("single", "random", 1)]
    assert math.isnan(chains[0].runs[0].value)


def test_ids_are_stable_and_depend_on_version_and_seed(tmp_path):
    m = load_manifest(write(tmp_path, BASE))
    ids = [r.run_id for c in expand(m, "1") for r in c.runs]
    assert ids == [r.run_id for c in expand(load_manifest(write(tmp_path, BASE)), "1")
                   for r in c.runs]
    assert len(set(ids)) == len(ids)
    assert set(ids).isdisjoint(r.run_id for c in expand(m, "2") for r in c.runs)
    other = load_manifest(write(tmp_path, BASE.replace("seed = 3", "seed = 4"), "o.toml"))
    assert set(ids).isdisjoint(r.run_id for c in expand(other, "1") for r in c.runs)


def test_seeds_come_from_seed_sequence(tmp_path):
    runs = [r for c in expand(load_manifest(write(tmp_path, BASE)), "1") for r in c.runs]
    assert len({r.seed for r in runs}) == len(runs)
    assert all(0 <= r.seed < 2 ** 63 for r in runs)
    assert derive_seed(3, runs[0].run_id) == runs[0].seed


def test_spec_json_round_trip(tmp_path):
    run = expand(load_manifest(write(tmp_path, BASE)), "1")[0].runs[1]
    assert spec_from_json(spec_to_json(run.spec)) == run.spec
    assert '"R":"inf"' in spec_to_json(run.spec)
