"""Incremental manifests (docs/store.md, a growing library): a changed manifest re-run into its run
directory keeps what is unchanged, runs what is new or changed, retires (and with --prune deletes)
the rest; the real pipeline on an embedded Ray, tiny budgets."""

from __future__ import annotations

import dataclasses
import os

import pyarrow.parquet as pq
import pytest

from pipeline.cli import main
from pipeline.errors import StoreError
from pipeline.export import export_run
from pipeline.jobs import all_runs, expand
from pipeline.manifest import load_manifest
from pipeline.runner import run_manifest
from pipeline.store import WALL_COLUMNS

GRAPH = """
name = "graph"
seed = 3
[defaults]
samples = 16
random_samples = 4
batch_size = 8
control_points = 1
samplers = ["independent"]
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[states.walk]
clip = "walk"
at = 0.8
{extra}
[[transitions]]
pairs = "all"
"""
FOURTH_STATE = '[states.walk_start]\nclip = "walk"\nat = 0.0\n'

PAIR = """
name = "pair"
seed = 5
{rig}
[defaults]
samples = 16
random_samples = 4
batch_size = 8
control_points = 1
samplers = ["independent"]
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[[transitions]]
from = "stand"
to = "crouch"
footsteps = 1
{sigma}
{second}
"""
SECOND = '[[transitions]]\nfrom = "crouch"\nto = "stand"\n'


@pytest.fixture(scope="module")
def ray_embedded():
    from pipeline.runner.cluster import ray_session

    with ray_session(workers=2) as cpus:
        yield cpus


def _manifest(tmp_path, name: str, text: str):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def _rows(out) -> dict[str, dict]:
    """runs.parquet as written (every column, wall clock included), by run id; NaN as "nan"
    so that equal rows compare equal."""
    return {r["run_id"]: {k: "nan" if v != v else v for k, v in r.items()}
            for r in pq.read_table(out / "runs.parquet").to_pylist()}


def _files(out) -> dict[str, bytes]:
    """The bytes of every run file (curves, best vectors, checkpoints)."""
    return {str(p.relative_to(out)): p.read_bytes() for d in ("curves", "best", "state")
            for p in (out / d).rglob("*") if p.is_file()}


def test_a_grown_graph_runs_only_the_new_transitions(ray_embedded, tmp_path):
    out = tmp_path / "run"
    small = _manifest(tmp_path, "graph3", GRAPH.format(extra=""))
    first = run_manifest(load_manifest(small), out)
    assert (first.runs_done, first.runs_failed) == (6, 0)
    rows, files = _rows(out), _files(out)

    grown = load_manifest(_manifest(tmp_path, "graph4", GRAPH.format(extra=FOURTH_STATE)))
    second = run_manifest(grown, out)
    assert (second.runs_skipped, second.runs_done, second.runs_failed) == (6, 6, 0)
    after = _rows(out)
    assert {k: after[k] for k in rows} == rows, "the old rows are byte-identical"
    for rel, data in files.items():
        assert (out / rel).read_bytes() == data, rel
    new = [r for k, r in after.items() if k not in rows]
    assert all("walk_start" in r["transition"] for r in new) and len(new) == 6
    # numbered after the old runs: 6 + the run's position in the grown manifest's expansion
    position = {j.run_id: j.order for j in all_runs(expand(grown))}
    assert [r["run_order"] for r in new] == [6 + position[r["run_id"]] for r in new]
    assert set(after) == {j.run_id for j in all_runs(expand(grown))}, "ids of a fresh run"
    # the same directory and manifest give the same rows
    third = run_manifest(grown, out)
    assert (third.runs_done, third.runs_skipped) == (0, 12)
    assert _rows(out) == after


def test_changed_runs_rerun_removed_ones_retire_and_come_back(ray_embedded, tmp_path):
    out = tmp_path / "run"
    a = load_manifest(_manifest(tmp_path, "a", PAIR.format(rig="", sigma="", second=SECOND)))
    b = load_manifest(_manifest(tmp_path, "b", PAIR.format(rig="", sigma="sigma = { J = 65 }",
                                                           second="")))
    assert run_manifest(a, out).runs_done == 2
    rows_a = _rows(out)
    old_t1, old_t2 = (next(r for r in rows_a.values() if r["transition"] == t)
                      for t in ("stand-crouch", "crouch-stand"))

    summary = run_manifest(b, out)
    assert (summary.runs_done, summary.runs_skipped) == (1, 0), "only the changed transition"
    rows_b = _rows(out)
    assert [r["transition"] for r in rows_b.values()] == ["stand-crouch"]
    (new_t1,) = rows_b.values()
    assert new_t1["sigma_J"] == 65 and new_t1["run_order"] == 2 and new_t1["warm_from"] == ""
    retired = {r["run_id"] for r in pq.read_table(out / "retired.parquet").to_pylist()}
    assert retired == set(rows_a), "both of A's runs are retired, kept on disk"
    assert (out / old_t2["best_path"]).is_file()
    exported = export_run(out, formats=["bvh"])
    assert {e.transition for e in exported.exported} | {n for n, _ in exported.skipped} == \
        {"stand-crouch"}, "the export leaves retired runs out"

    back = run_manifest(a, out)
    assert back.runs_done == 0, "A's runs come back without running"
    assert _rows(out) == rows_a
    assert {r["run_id"] for r in pq.read_table(out / "retired.parquet").to_pylist()} == \
        {new_t1["run_id"]}

    pruned = run_manifest(a, out, prune=True)
    assert pruned.runs_done == 0 and pq.read_table(out / "retired.parquet").num_rows == 0
    assert not (out / new_t1["best_path"]).exists()
    assert not list(out.glob(f"curves/**/part-{new_t1['run_id']}.parquet"))
    assert (out / old_t1["best_path"]).is_file() and _rows(out) == rows_a


def test_prune_removes_the_clip_folders_of_transitions_gone(ray_embedded, tmp_path):
    out = tmp_path / "run"
    a = load_manifest(_manifest(tmp_path, "a", PAIR.format(rig="", sigma="", second=SECOND)))
    b = load_manifest(_manifest(tmp_path, "b", PAIR.format(rig="", sigma="", second="")))
    run_manifest(a, out)
    for name in ("stand-crouch", "crouch-stand"):
        (out / "clips" / name).mkdir(parents=True)
        (out / "clips" / name / "transition.json").write_text("{}")
    assert run_manifest(b, out).runs_done == 0, "stand-crouch is unchanged"
    assert (out / "clips" / "crouch-stand").is_dir(), "kept on disk without --prune"
    run_manifest(b, out, prune=True)
    assert not (out / "clips" / "crouch-stand").exists()
    assert (out / "clips" / "stand-crouch" / "transition.json").is_file()
    assert [r["transition"] for r in _rows(out).values()] == ["stand-crouch"]


def _snapshot(out) -> dict[str, tuple[int, int]]:
    return {str(p): (p.stat().st_size, p.stat().st_mtime_ns) for p in out.rglob("*")}


def test_a_changed_rig_is_refused_and_nothing_is_written(tmp_path, ray_embedded):
    out = tmp_path / "run"
    a = load_manifest(_manifest(tmp_path, "a", PAIR.format(rig="", sigma="", second="")))
    run_manifest(a, out)
    before = _snapshot(out)
    # one rig ships, and a manifest's clips must be of its rig: the other rig's manifest as
    # it would load
    other = dataclasses.replace(a, rig="humanoid31", name="r")
    with pytest.raises(StoreError, match="rig 'humanoid30'.*'humanoid31'.*different library"):
        run_manifest(other, out)
    assert _snapshot(out) == before


def test_a_hand_edited_runs_table_is_one_clear_error(tmp_path, ray_embedded, capsys):
    out = tmp_path / "run"
    path = _manifest(tmp_path, "a", PAIR.format(rig="", sigma="", second=""))
    run_manifest(load_manifest(path), out)
    (out / "runs.parquet").write_bytes(b"not parquet")
    changed = _manifest(tmp_path, "b", PAIR.format(rig="", sigma="sigma = { J = 65 }",
                                                   second=""))
    before = _snapshot(out)
    assert main(["run", str(changed), "--out", str(out), "--no-export", "--no-report"]) == 2
    err = capsys.readouterr().err
    assert "runs.parquet: not a readable runs table" in err and "edited by hand" in err
    assert err.count("\n") == 1 and _snapshot(out) == before


def test_validate_says_what_would_be_kept_rerun_added_and_retired(ray_embedded, tmp_path,
                                                                  capsys):
    out = tmp_path / "run"
    small = _manifest(tmp_path, "graph3", GRAPH.format(extra=""))
    assert main(["validate", str(small), "--out", str(out), "--no-calibrate"]) == 0
    assert "a new run directory" in capsys.readouterr().out
    run_manifest(load_manifest(small), out)
    grown = _manifest(tmp_path, "graph4", GRAPH.format(extra=FOURTH_STATE).replace(
        "[[transitions]]\npairs", '[[transitions]]\nfrom = "stand"\nto = "crouch"\n'
        'sigma = { J = 65 }\n[[transitions]]\npairs'))
    before = _snapshot(out)
    assert main(["validate", str(grown), "--out", str(out), "--no-calibrate"]) == 0
    text = capsys.readouterr().out
    assert "5 run(s) kept, 0 resumed, 1 changed, 6 added, 1 retired" in text
    assert "changed    stand-crouch (1 run(s))" in text
    assert "to run       7 run(s), 112 evaluations" in text
    assert _snapshot(out) == before, "validate writes nothing"
    three = _manifest(tmp_path, "two", GRAPH.format(extra="").replace(
        'pairs = "all"', 'pairs = "all"\nstates = ["stand", "crouch"]'))
    assert main(["validate", str(three), "--out", str(out), "--no-calibrate"]) == 0
    text = capsys.readouterr().out
    assert "2 run(s) kept, 0 resumed, 0 changed, 0 added, 4 retired" in text
    assert "--prune" in text


def test_an_unchanged_manifest_is_a_resume_as_before(ray_embedded, tmp_path, capsys):
    out = tmp_path / "run"
    path = _manifest(tmp_path, "a", PAIR.format(rig="", sigma="", second=""))
    run_manifest(load_manifest(path), out)
    mtime = os.stat(out / "runs.parquet").st_mtime_ns
    assert main(["validate", str(path), "--out", str(out), "--no-calibrate"]) == 0
    assert "this manifest's run; 1 run(s) finished, 0 to run" in capsys.readouterr().out
    assert run_manifest(load_manifest(path), out).runs_skipped == 1
    assert os.stat(out / "runs.parquet").st_mtime_ns == mtime, "nothing to rewrite"


def test_check_understands_a_growing_library_and_its_prune(ray_embedded, tmp_path, capsys):
    out = tmp_path / "run"
    a = load_manifest(_manifest(tmp_path, "a", PAIR.format(rig="", sigma="", second=SECOND)))
    b = load_manifest(_manifest(tmp_path, "b", PAIR.format(rig="", sigma="sigma = { J = 65 }",
                                                           second="")))
    run_manifest(a, out)
    run_manifest(b, out)  # A's two runs retired, B's one run current
    assert main(["check", str(out)]) == 0
    text = capsys.readouterr().out
    assert "checked 3 finished run(s)" in text and "no damage" in text
    assert "not recorded" not in text, "a retired run's curves are recorded (retired.parquet)"
    gone = next(r for r in pq.read_table(out / "retired.parquet").to_pylist()
                if r["transition"] == "crouch-stand")
    (out / gone["best_path"]).write_bytes(b"damaged")
    assert main(["check", str(out)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert any(f"retired run {gone['run_id']}: `run --prune` deletes it" in ln for ln in lines)
    assert lines[-1].endswith(f"--out {out} --prune"), lines[-1]
    # a retired run's damage is no reason to re-run anything; --prune deletes it
    summary = run_manifest(b, out, prune=True)
    assert (summary.runs_done, summary.runs_failed) == (0, 0)
    assert main(["check", str(out)]) == 0
    assert "checked 1 finished run(s)" in capsys.readouterr().out


def test_a_grown_library_verifies_the_runs_it_keeps(ray_embedded, tmp_path):
    out = tmp_path / "run"
    a = load_manifest(_manifest(tmp_path, "a", PAIR.format(rig="", sigma="", second=SECOND)))
    run_manifest(a, out)
    rows = _rows(out)
    kept = next(r for r in rows.values() if r["transition"] == "stand-crouch")
    part = next(out.glob(f"curves/**/part-{kept['run_id']}.parquet"))
    part.write_bytes(part.read_bytes()[:100])
    # crouch-stand re-tuned; stand-crouch would be kept, but its curves are damaged
    b = load_manifest(_manifest(tmp_path, "b", PAIR.format(
        rig="", sigma="", second=SECOND + "sigma = { J = 65 }\n")))
    notes = []
    summary = run_manifest(b, out, notify=notes.append)
    assert summary.runs_done == 2, "the damaged kept run and the changed one"
    assert any(f"run {kept['run_id']} runs again" in n for n in notes), notes
    again = _rows(out)[kept["run_id"]]
    same = {k for k in kept if k not in WALL_COLUMNS}
    assert {k: again[k] for k in same} == {k: kept[k] for k in same}, "repaired as it was"
    assert main(["check", str(out)]) == 0
