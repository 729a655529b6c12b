"""Retries (``pipeline.retries``): the policy, the expansion, the phases of a run and the
export's choice among a transition's runs, on the real problem and a real local Ray."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from pipeline.errors import ManifestError
from pipeline.jobs import expand, summarize
from pipeline.manifest import load_manifest
from pipeline.retries import AUTO_MIN_SAMPLES, AUTO_RETRIES, MAX_RETRIES, retries_for
from pipeline.runner.retry_phase import levels, run_in_phases
from pipeline.store import load_runs

ROOT = Path(__file__).resolve().parents[1]

BACK = """
[[transitions]]
from = "crouch"
to = "stand"
"""


@pytest.fixture(scope="module")
def two(exporting_manifest_text) -> str:
    """The shared exporting manifest (stand -> crouch, 12 samples) and crouch -> stand, with a
    ``{retries}`` line in its defaults."""
    return exporting_manifest_text.replace("[defaults]\n", "[defaults]\n{retries}\n") + BACK


def _manifest(tmp_path, text: str, retries: str = "") -> object:
    path = tmp_path / "m.toml"
    path.write_text(text.format(retries=retries))
    return load_manifest(path)


def test_auto_retries_a_full_budget_once_and_a_quick_look_or_a_sweep_never():
    assert retries_for(None, AUTO_MIN_SAMPLES, scheduled=False) == AUTO_RETRIES == 1
    assert retries_for(None, AUTO_MIN_SAMPLES - 1, scheduled=False) == 0
    assert retries_for(2, 12, scheduled=False) == 2  # what the manifest says
    assert retries_for(2, 4000, scheduled=True) == 0


@pytest.mark.parametrize("bad", ['"twice"', "-1", f"{MAX_RETRIES + 1}", "1.5", "true"])
def test_a_bad_retries_setting_is_one_error_naming_it(tmp_path, two, bad):
    with pytest.raises(ManifestError) as err:
        _manifest(tmp_path, two, f"retries = {bad}")
    assert "defaults.retries" in str(err.value) and '"auto"' in str(err.value)


def test_retries_come_last_with_the_ids_of_the_next_repeat(tmp_path, two):
    m = _manifest(tmp_path, two, "retries = 2")
    chains = expand(m)
    assert [c.retry for c in chains] == [False, False, True, True, True, True]
    again = {r.run_id: r for c in expand(dataclasses.replace(m, retries=0).with_repeats(3))
             for r in c.runs}
    for c in chains:
        job = c.runs[0]
        assert again[job.run_id].repeat == job.repeat and again[job.run_id].seed == job.seed
    # first runs keep their places (run order) whatever the retries
    first = [c.runs[0].order for c in expand(dataclasses.replace(m, retries=0))]
    assert [c.runs[0].order for c in chains[:2]] == first
    assert [[c.runs[0].transition for c in lv] for lv in levels(chains)] == \
        [["stand-crouch", "crouch-stand"]] * 2
    s = summarize(chains)
    assert (s.runs, s.evaluations, s.retry_runs, s.retry_evaluations) == (2, 24, 4, 48)


def test_the_studio_graph_may_retry_each_transition_once():
    m = load_manifest(ROOT / "manifests" / "studio-graph.toml")
    s = summarize(expand(m))
    assert m.retries is None and (s.runs, s.retry_runs) == (56, 56)


def test_each_level_runs_only_what_the_gate_names(tmp_path, two):
    chains = expand(_manifest(tmp_path, two, "retries = 2"))
    ran, asked = [], []

    def run(cs):
        ran.append([(c.runs[0].transition, c.runs[0].repeat) for c in cs])
        from pipeline.runner.driver import RunSummary

        return RunSummary(len(cs), runs_done=len(cs))

    def gate(names):
        asked.append(list(names))
        return ["crouch-stand"]

    summary = run_in_phases(chains, run, gate)
    assert ran == [[("stand-crouch", 0), ("crouch-stand", 0)], [("crouch-stand", 1)],
                   [("crouch-stand", 2)]]
    assert asked == [["stand-crouch", "crouch-stand"]] * 2
    assert summary.runs_done == 4
    ran.clear()
    run_in_phases(chains, run, None)  # no gate: no retries
    assert ran == [[("stand-crouch", 0), ("crouch-stand", 0)]]


def test_ctrl_c_while_judging_ends_the_run_interrupted(tmp_path, two):
    from pipeline.runner.driver import RunSummary

    chains = expand(_manifest(tmp_path, two, "retries = 1"))
    ran = []

    def gate(names):
        raise KeyboardInterrupt

    summary = run_in_phases(chains, lambda cs: ran.append(cs) or RunSummary(len(cs)), gate)
    assert summary.interrupted and len(ran) == 1  # the first runs only; a resume judges again


@pytest.fixture(scope="module")
def retried(tmp_path_factory, two):
    """The two-transition manifest with one retry, run on a local Ray with the export's own
    gate: at 12 samples no clip is physics better, so both transitions run again."""
    from pipeline.export.choice import retry_gate
    from pipeline.runner import run_manifest
    from pipeline.runner.cluster import ray_session

    tmp = tmp_path_factory.mktemp("retry")
    out = tmp / "run"
    notes: list[str] = []
    with ray_session(workers=2):
        summary = run_manifest(_manifest(tmp, two, "retries = 1"), out, notify=notes.append,
                               retry_gate=retry_gate(out, workers=1))
    return out, summary, notes


def test_a_run_retries_the_transitions_whose_clip_is_not_physics_better(retried):
    out, summary, notes = retried
    runs = load_runs(out)
    assert sorted(zip(runs.transition, runs.repeat)) == [
        ("crouch-stand", 0), ("crouch-stand", 1), ("stand-crouch", 0), ("stand-crouch", 1)]
    assert summary.runs_done == 4 and not summary.interrupted
    assert any(n.startswith("retry 1: 2 of 2 transitions") for n in notes), notes


def test_the_export_ships_the_best_clip_of_all_a_transitions_runs(retried):
    import json

    from pipeline.export import export_run
    from pipeline.export.choice import choose_run, ranked_rows
    from pipeline.export.run import export_cut, export_end
    from pipeline.quality.verdict import SEVERITY

    out, _, _ = retried
    export_run(out, formats=("bvh",), workers=1)
    runs = load_runs(out)
    assert len(ranked_rows(runs[runs.transition == "stand-crouch"])) == 2  # both runs ok
    for name in ("stand-crouch", "crouch-stand"):
        rows = ranked_rows(runs[runs.transition == name])
        if not rows:  # no run ok (no transition): ships its crossfade, no choice to make
            continue
        meta = json.loads((out / "clips" / name / "transition.json").read_text())
        each = [choose_run(out, name, [r], {}, fps=30.0, end=export_end(out),
                           cut=export_cut(out)).cut.motion.verdict for r in rows]
        best = max(SEVERITY[v] for v in each)
        assert SEVERITY[meta["verdict"]] == best  # no run ships a better clip
        first = next(r for r, v in zip(rows, each) if SEVERITY[v] == best)
        assert meta["run_id"] == first["run_id"]  # the first of those by fitness


def test_the_gates_judgements_serve_the_export_bit_for_bit(retried, tmp_path):
    """The export reuses the gate's kept judgements (``judged.json``: it rebuilds only the
    clip that ships); without them it searches every cut again and writes the same bytes."""
    import shutil

    from pipeline.export import export_run
    from pipeline.export.choice import JUDGED

    out, _, _ = retried
    assert (out / JUDGED).is_file()
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    (copy / JUDGED).unlink()
    for d in (out, copy):
        export_run(d, formats=("bvh",), workers=1)
    for name in ("stand-crouch", "crouch-stand"):
        for f in ("transition.json", "transition.bvh"):
            assert (out / "clips" / name / f).read_bytes() == \
                (copy / "clips" / name / f).read_bytes(), (name, f)
