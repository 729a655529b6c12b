"""``export --variants``: the best clip of every schedule step, and the report's side-by-side
table of them (docs/manifest.md, re-tuning), on a small real run directory built in this process."""

from __future__ import annotations

import json

import pytest

from pipeline.cli import main
from pipeline.export.variants import export_variants, variant_rows
from pipeline.store import load_runs

SWEEP = """
name = "variants-test"
seed = 4
[defaults]
samples = 12
random_samples = 4
batch_size = 6
control_points = 5
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
at = 0.5
[[transitions]]
from = "stand"
to = "crouch"
[[schedules]]
name = "jerk"
vary = "sigma.J"
values = [200, 110, 65]
samplers = ["sequential", "independent"]
"""
NAMES = ["sigma.J=200", "sigma.J=110", "sigma.J=65"]


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory, build_run_dir):
    root = tmp_path_factory.mktemp("variants")
    (root / "m.toml").write_text(SWEEP)
    return build_run_dir(root / "m.toml", root / "run")


def test_the_best_run_of_every_step_is_a_variant(sweep_dir):
    runs = load_runs(sweep_dir)
    chosen = variant_rows(runs)["stand-crouch"]
    assert list(chosen) == NAMES
    for name, row in chosen.items():
        step = runs[(runs.value == row["value"]) & (runs.status == "ok")]
        assert row["best_fitness"] == step.best_fitness.max() and len(step) == 2


def test_export_variants_writes_a_glb_and_a_sidecar_per_step(sweep_dir):
    folder = sweep_dir / "clips" / "stand-crouch" / "variants"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "sigma.J=999.glb").write_bytes(b"an older export's variant")
    summary = export_variants(sweep_dir, formats=["glb"])
    assert not summary.skipped and [v.name for v in summary.exported] == NAMES
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        f"{n}.{ext}" for n in NAMES for ext in ("glb", "json")), "the stale variant is gone"
    chosen = variant_rows(load_runs(sweep_dir))["stand-crouch"]
    for name in NAMES:
        meta = json.loads((folder / f"{name}.json").read_text())
        assert meta["variant"] == {"vary": "sigma.J", "value": chosen[name]["value"],
                                   "label": name}
        assert meta["run_id"] == chosen[name]["run_id"] and meta["sigmas"]["J"] == \
            chosen[name]["value"]
        assert meta["files"] == {"variant.glb": f"{name}.glb"}
        assert (folder / f"{name}.glb").read_bytes()[:4] == b"glTF"
        # cut as the transition's own clip is: searched near the optimizer's cut
        assert meta["cut"]["mode"] == "search" and meta["cut"]["tried"] >= 1
        t_cut, clip = meta["cut"]["t_max"], meta["clip"]
        assert t_cut - 1e-9 <= clip["duration"] < t_cut + 1 / clip["fps"] + 1e-9


def test_variant_glbs_pass_the_gltf_validator(sweep_dir, validator):
    summary = export_variants(sweep_dir, formats=["glb"])
    reports = validator([v.files["variant.glb"] for v in summary.exported])
    assert all(r["issues"]["numErrors"] == 0 and r["issues"]["numWarnings"] == 0
               for r in reports)


def test_the_cli_exports_variants(sweep_dir, capsys):
    assert main(["export", str(sweep_dir), "--variants", "--format", "glb"]) == 0
    out = capsys.readouterr().out
    for name in NAMES:
        assert f"stand-crouch variant {name}: fitness" in out


def test_the_report_shows_the_variants_side_by_side(sweep_dir):
    from reports import render_report

    export_variants(sweep_dir, formats=["glb"])
    folder = sweep_dir / "clips" / "stand-crouch" / "variants"
    stale = json.loads((folder / "sigma.J=65.json").read_text())
    stale["run_id"] = "0000000000000000"  # a run no longer in runs.parquet
    (folder / "sigma.J=5.json").write_text(json.dumps(stale))
    html = render_report(sweep_dir, renderer="skeleton").read_text()
    section = html[html.index('<section class="part" id="variants">'):]
    section = section[:section.index("</section>")]
    for name in NAMES:
        assert f'data-kind="variant" data-variant="{name}"' in section
        assert f'href="../clips/stand-crouch/variants/{name}.glb"' in section
    assert "sigma.J=5" not in section, "a sidecar of a run not in runs.parquet is left out"
    assert section.count('class="num key"') == 1, "the best fitness is marked once"
    assert '<a href="#variants">Variants</a>' in html
    (folder / "sigma.J=5.json").unlink()


def test_no_variants_no_section(tmp_path, build_run_dir, run_manifest_text):
    from reports import render_report

    (tmp_path / "m.toml").write_text(run_manifest_text.replace("[[transitions]]\nname = \"turn\"",
                                                          "[[transitions]]\nname = \"x\""))
    run_dir = build_run_dir(tmp_path / "m.toml", tmp_path / "run")
    assert export_variants(run_dir).exported == []
    html = render_report(run_dir, renderer="skeleton").read_text()
    assert 'id="variants"' not in html
