"""The manifest expanded into runs (``pipeline.jobs``: counts, chaining, ids, seeds, specs)
and the per-transition settings it resolves (the export options, min_duration, the layer,
the guess, warm starts and the "auto" sigmas). The manifest's own parsing and its errors:
``test_manifest.py``, whose helpers these tests share."""

from __future__ import annotations

import math

import pytest

from pipeline.jobs import derive_seed, expand, spec_from_json, spec_to_json, summarize
from pipeline.manifest import dumps_toml, fingerprint, load_manifest, to_dict
from pipeline.paths import manifests_dir
from test_manifest import BASE, error, load, write


def _with_walk() -> str:
    """BASE without its schedules and with a walk state (walk@0.8) beside stand and crouch."""
    return BASE[:BASE.index("[[schedules]]")].replace(
        '[states.crouch]', '[states.walk]\nclip = "walk"\nat = 0.8\n[states.crouch]')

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


def test_export_end_option(tmp_path):
    m = load(tmp_path, BASE)
    assert m.export_end == "planted"  # the default outside the thesis manifests
    linear = load(tmp_path, BASE + '\n[export]\nend = "linear"\n')
    assert linear.export_end == "linear"
    # how clips are exported does not change the runs: the run directory keeps resuming
    assert fingerprint(linear, "v") == fingerprint(m, "v")
    again = load(tmp_path, dumps_toml(to_dict(linear)))
    assert again.export_end == "linear"
    err = error(tmp_path, BASE + '\n[export]\nend = "cubic"\n')
    assert err.field == "export.end" and "linear" in str(err)


def test_export_cut_option(tmp_path):
    m = load(tmp_path, BASE)
    assert m.export_cut == "search"  # the default outside the thesis manifests
    kept = load(tmp_path, BASE + '\n[export]\ncut = "fitness"\n')
    assert kept.export_cut == "fitness"
    assert fingerprint(kept, "v") == fingerprint(m, "v")  # a re-export, never a re-run
    assert load(tmp_path, dumps_toml(to_dict(kept))).export_cut == "fitness"
    err = error(tmp_path, BASE + '\n[export]\ncut = "best"\n')
    assert err.field == "export.cut" and "'search' or 'fitness', got 'best'" in str(err)


@pytest.mark.parametrize("case", range(1, 7))
def test_thesis_manifests_keep_the_linear_end_and_the_fitness_cut(case):
    m = load_manifest(manifests_dir() / "thesis" / f"case{case}.toml", check_clips=False)
    assert m.export_end == "linear" and m.export_cut == "fitness"


def test_min_duration_default_override_and_spec(tmp_path):
    m = load(tmp_path, BASE.replace('to = "crouch"', 'to = "crouch"\nmin_duration = 0.5'))
    (tr,) = m.transitions
    assert tr.settings.min_duration == 0.5
    job = expand(m, "1")[0].runs[0]
    assert job.spec.min_duration == 0.5
    assert spec_from_json(spec_to_json(job.spec)) == job.spec
    assert load(tmp_path, BASE).transitions[0].settings.min_duration == 0.3
    assert to_dict(m)["transitions"][0]["min_duration"] == 0.5


def test_a_spec_recorded_before_min_duration_replays_the_old_cut(tmp_path):
    """Rows written before the setting existed have no min_duration: they cut anywhere (0)."""
    run = expand(load_manifest(write(tmp_path, BASE)), "1")[0].runs[0]
    old = spec_to_json(run.spec).replace(',"min_duration":0.3', "")
    assert "min_duration" not in old and spec_from_json(old).min_duration == 0.0


@pytest.mark.parametrize("case", [f"case{k}" for k in range(1, 7)])
def test_thesis_manifests_keep_the_thesis_method(case):
    m = load_manifest(manifests_dir() / "thesis" / f"{case}.toml")
    assert {t.settings.min_duration for t in m.transitions} == {0.0}
    assert {(t.settings.balance, t.settings.guess) for t in m.transitions} == {(None, None)}
    for chain in expand(m, "1"):
        assert all(r.spec.balance is None and r.spec.guess is None for r in chain.runs)


def test_balance_and_guess_settings(tmp_path):
    from pipeline.motion.balance import BalanceGains
    from pipeline.motion.guesses import CrossfadeGuess

    text = BASE.replace("random_samples = 10", "random_samples = 10\nbalance = true\n"
                        "guess = { delay = 0.2, torque = 1.0 }")
    text = text.replace('to = "crouch"', 'to = "crouch"\nbalance = { torso = 2.0 }')
    m = load(tmp_path, text)
    s = m.transitions[0].settings
    assert s.balance == BalanceGains(torso=2.0)
    assert s.guess == CrossfadeGuess(delay=0.2, torque=1.0)
    job = expand(m, "1")[0].runs[0]
    assert job.spec.balance == s.balance and job.spec.guess == s.guess
    assert spec_from_json(spec_to_json(job.spec)) == job.spec
    again = load(tmp_path, dumps_toml(to_dict(m)), )
    assert again.transitions[0].settings == s
    plain = load(tmp_path, BASE).transitions[0].settings  # still: the thesis's method
    assert plain.balance is None and plain.guess is None
    d = to_dict(load(tmp_path, BASE))["transitions"][0]
    assert "balance" not in d and "guess" not in d, "off layers are not part of the identity"
    off = load(tmp_path, text.replace("balance = true", "balance = false")
               .replace('\nbalance = { torso = 2.0 }', '\nguess = "thesis"'))
    assert off.transitions[0].settings.balance is None
    assert off.transitions[0].settings.guess is None


def test_auto_settings_follow_the_motion(tmp_path):
    """Still transitions keep the thesis's method; moving ones get the layer, the crossfade
    guess and sigma_J 1000 (pipeline.defaults), unless the manifest says otherwise."""
    from pipeline.defaults import DEFAULTS, OUT_OF_MOTION

    MOVING_DEFAULTS = DEFAULTS[OUT_OF_MOTION]

    text = _with_walk()
    text = text.replace('sigma = { J = 50, R = "off" }', 'sigma = { R = "off" }') + """
[[transitions]]
from = "walk"
to = "crouch"
[[transitions]]
from = "walk"
to = "stand"
balance = false
sigma = { J = 300, P = 0.25 }
[[transitions]]
from = "crouch"
to = "walk"
"""
    m = load(tmp_path, text)
    specs = {c.runs[0].transition: c.runs[0].spec for c in expand(m, "1")}
    still, moving, fixed = specs["stand-crouch"], specs["walk-crouch"], specs["walk-stand"]
    assert (still.balance, still.guess, still.sigmas.J) == (None, None, 100.0)
    assert (moving.balance, moving.guess, moving.sigmas.J) == (
        MOVING_DEFAULTS.balance, MOVING_DEFAULTS.guess, 1000.0)
    assert (fixed.balance, fixed.guess, fixed.sigmas.J) == (None, MOVING_DEFAULTS.guess, 300.0)
    assert math.isinf(moving.sigmas.R)
    assert (still.sigmas.P, moving.sigmas.P, fixed.sigmas.P) == (0.2, 0.05, 0.25)
    # the foot-slip goal: on out of motion into a still target only
    assert math.isinf(still.sigmas.S) and moving.sigmas.S == 0.3 and fixed.sigmas.S == 0.3
    assert math.isinf(specs["crouch-walk"].sigmas.S)
    d = to_dict(m)["transitions"]
    assert ["S" in t["sigma"] for t in d] == [False, True, True, False]
    assert d[0]["sigma"]["J"] == 100.0 and d[1]["sigma"]["J"] == 1000.0
    assert [t["sigma"]["P"] for t in d] == [0.2, 0.05, 0.25, 0.2]  # into the walk: 0.2
    into = specs["crouch-walk"]
    assert (into.balance, into.sigmas.J, into.sigmas.P) == (MOVING_DEFAULTS.balance, 1000.0, 0.2)
    assert d[2]["sigma"]["J"] == 300.0 and d[2]["balance"] is False and "guess" in d[2]
    again = load(tmp_path, dumps_toml(to_dict(m)))
    assert [c.runs[0].spec for c in expand(again, "1")] == [c.runs[0].spec for c in expand(m, "1")]


def test_warm_start_default_override_and_identity(tmp_path):
    m = load(tmp_path, BASE)
    assert m.transitions[0].warm_start is True
    off = load(tmp_path, BASE.replace("[defaults]\n", "[defaults]\nwarm_start = false\n"))
    assert off.transitions[0].warm_start is False
    on_again = load(tmp_path, BASE.replace("[defaults]\n", "[defaults]\nwarm_start = false\n")
                    .replace('footsteps = 1', 'footsteps = 1\nwarm_start = true'))
    assert on_again.transitions[0].warm_start is True
    ids = [r.run_id for c in expand(m) for r in c.runs]
    assert [r.run_id for c in expand(off) for r in c.runs] == ids, "not part of run ids"
    resolved = write(tmp_path, dumps_toml(to_dict(off)), "resolved.toml")
    assert load_manifest(resolved).transitions[0].warm_start is False
    assert "warm_start" not in dumps_toml(to_dict(m)), "written only when off"
    e = error(tmp_path, BASE.replace('footsteps = 1', 'footsteps = 1\nwarm_start = "no"'))
    assert e.field == "transitions[0].warm_start" and "expected true or false" in str(e)


@pytest.mark.parametrize("case", range(1, 7))
def test_thesis_manifests_rerun_cold(case):
    m = load_manifest(manifests_dir() / "thesis" / f"case{case}.toml", check_clips=False)
    assert not any(t.warm_start for t in m.transitions)


def test_sigma_s_auto_off_and_explicit(tmp_path):
    """sigma S: "auto" (the default) is 0.3 m/s out of motion into a still target; "off" or a
    number is taken as written, and a still transition's run ids do not change."""
    text = _with_walk()
    walk = '\n[[transitions]]\nfrom = "walk"\nto = "crouch"\n'
    specs = lambda t: {c.runs[0].transition: c.runs[0].spec  # noqa: E731
                       for c in expand(load(tmp_path, t), "1")}
    auto = specs(text + walk)
    off = specs(text + walk + 'sigma = { S = "off" }\n')
    fixed = specs(text + walk + 'sigma = { S = 0.5 }\n')
    assert auto["walk-crouch"].sigmas.S == 0.3 and fixed["walk-crouch"].sigmas.S == 0.5
    assert math.isinf(off["walk-crouch"].sigmas.S)
    assert auto["stand-crouch"] == off["stand-crouch"] and math.isinf(auto["stand-crouch"].sigmas.S)
    e = error(tmp_path, text + walk + 'sigma = { S = "fast" }\n')
    assert e.field == "transitions[1].sigma.S"


def test_sigma_p_auto_in_a_transition_overrides_the_defaults_value(tmp_path):
    """[defaults] may set sigma P for every transition; a transition's P = "auto" takes the
    moving default (0.05 m) back, one that sets nothing inherits the defaults' value."""
    text = _with_walk()
    text = text.replace('sigma = { J = 50, R = "off" }', 'sigma = { P = 0.3 }') + """
[[transitions]]
from = "walk"
to = "crouch"
sigma = { P = "auto" }
[[transitions]]
from = "walk"
to = "stand"
"""
    specs = {c.runs[0].transition: c.runs[0].spec for c in expand(load(tmp_path, text), "1")}
    assert specs["walk-crouch"].sigmas.P == 0.05
    assert specs["walk-stand"].sigmas.P == 0.3 and specs["stand-crouch"].sigmas.P == 0.3


def test_sigma_r_auto_takes_the_policys_root_goal_back(tmp_path):
    """The root goal's sigma is a policy entry too: unset or "auto" it is the transition's
    case default (pipeline.defaults), a [defaults] value is inherited, a number wins."""
    from pipeline.defaults import DEFAULTS, OUT_OF_MOTION, STILL

    text = _with_walk() + """
[[transitions]]
from = "walk"
to = "crouch"
sigma = { R = "auto" }
[[transitions]]
from = "walk"
to = "stand"
[[transitions]]
from = "crouch"
to = "stand"
sigma = { R = 0.3 }
"""
    m = load(tmp_path, text)
    specs = {c.runs[0].transition: c.runs[0].spec for c in expand(m, "1")}
    assert specs["walk-crouch"].sigmas.R == DEFAULTS[OUT_OF_MOTION].sigmas.R
    assert math.isinf(specs["walk-stand"].sigmas.R)  # [defaults] R = "off"
    assert specs["crouch-stand"].sigmas.R == 0.3
    unset = load(tmp_path, text.replace('sigma = { J = 50, R = "off" }', ''))
    assert unset.transitions[0].settings.sigmas.R == DEFAULTS[STILL].sigmas.R
    assert "sigma.R" in unset.transitions[0].resolution.auto
