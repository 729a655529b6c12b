"""``bench thesis``: a thesis case at a tiny budget per run through the real driver on Ray
(the numbers mean nothing); an interrupted run resumed gives the table of the same runs done
in one go."""

import argparse
import json

import pandas as pd
import pytest

from pipeline.bench import thesis, thesis_table
from pipeline.cli import main

TINY = ["--repeats", "2", "--budget-scale", "0.0025", "--workers", "2"]  # 10 samples per run


def _args(out) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    thesis.add_arguments(parser)
    return parser.parse_args(["case3", *TINY, "--out", str(out), "--no-report"])


def _stop_after(runs: int):
    def progress(p) -> None:
        if p.runs_done >= runs:
            raise KeyboardInterrupt  # what Ctrl-C does to the driver
    return progress


def _uninterrupted_table(tmp_path, build_run_dir) -> bytes:
    """The table of the same manifest run in this process from start to end (no Ray)."""
    from pipeline.manifest import dumps_toml, to_dict

    args = _args(tmp_path)
    manifest = thesis.case_manifest("case3", repeats=args.repeats,
                                    budget_scale=args.budget_scale, extra=())
    path = tmp_path / "resolved.toml"
    path.write_text(dumps_toml(to_dict(manifest)))
    ref = build_run_dir(path, tmp_path / "ref")
    thesis_table.write_csv(thesis_table.read_table(ref), tmp_path / "ref.csv")
    return (tmp_path / "ref.csv").read_bytes()


def test_an_interrupted_tiny_case3_resumes_to_the_uninterrupted_table(tmp_path, capsys,
                                                                       build_run_dir):
    part = tmp_path / "part"
    _, ok = thesis.run_case("case3", _args(part), progress_fn=_stop_after(3))
    assert not ok
    root = part / "case3-b10"
    partial = pd.read_csv(root / "bench" / "thesis.csv")
    assert partial.runs.sum() < 20, "the interruption left runs to do"
    capsys.readouterr()

    assert main(["bench", "thesis", "case3", *TINY, "--out", str(part)]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["case3"]
    assert (result["budget"], result["repeats"]) == (10, 2)
    assert list(result["sequential_vs_independent"]) == \
        [f"sigma-J sigma.J={v}" for v in (200, 155, 110, 65, 20)]
    table = pd.read_csv(root / "bench" / "thesis.csv")
    assert list(table.columns) == list(thesis_table.COLUMNS)
    assert len(table) == 10 and set(table.runs) == {2}
    assert ((table.final_q25 <= table.final_mean + 1e-12)
            & (table.final_mean <= table.final_q75 + 1e-12)).all()
    assert table.p_mannwhitney.between(0, 1).all()
    assert (root / "bench" / "thesis.csv").read_bytes() == \
        _uninterrupted_table(tmp_path, build_run_dir)
    html = (root / "report" / "index.html").read_text()
    assert 'data-kind="bench"' in html and "data:image/png;base64," in html
    assert "Mann-Whitney U" in html
    assert (root / "bench" / "thesis.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_an_unknown_case_and_sampler_are_refused(capsys):
    assert main(["bench", "thesis", "case7"]) == 2
    assert "unknown case 'case7'" in capsys.readouterr().err
    assert main(["bench", "thesis", "case3", "--samplers", "nope"]) == 2
    assert "--samplers" in capsys.readouterr().err


def test_the_mann_whitney_p_value_is_scipys():
    from scipy.stats import mannwhitneyu

    from reports.tables import mann_whitney_p

    a, b = [0.1, 0.2, 0.3, 0.4], [0.35, 0.5, 0.6, 0.7]
    assert mann_whitney_p(a, b) == pytest.approx(mannwhitneyu(a, b).pvalue)
    assert mann_whitney_p([0.2, 0.2], [0.2, 0.2]) == 1.0
    assert mann_whitney_p([0.2], [0.1, 0.3]) != mann_whitney_p([0.2], [0.1, 0.3])  # NaN
