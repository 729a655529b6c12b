"""``bench retune --quick``: a finished run, two edits, each re-run warm and cold into copies of
its run directory (the real pipeline on Ray, tiny budgets; the numbers mean nothing)."""

import json

import pytest

from pipeline.bench import retune
from pipeline.cli import main
from pipeline.store import load_runs


def test_quick_bench_runs_warm_and_cold_and_prints_the_json(tmp_path, capsys):
    out = tmp_path / "br"
    argv = ["bench", "retune", "--quick", "--workers", "2", "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out.strip().splitlines()
    result = json.loads(text[-1])
    assert set(result["warm_samples_to_cold_best"]) == set(retune.EDITS)
    for edit in retune.EDITS:
        n = result["warm_samples_to_cold_best"][edit]
        assert n is None or 1 <= n <= result["budget"]
        assert result["cold_samples_to_cold_best"][edit] <= result["budget"]
    assert result["warm_started"] is True and result["evaluations"] == 5 * 2 * 64
    root = out / "64x2-cma-warm"
    base = set(load_runs(root / "base").run_id)
    for edit in retune.EDITS:
        warm, cold = load_runs(root / f"{edit}-warm"), load_runs(root / f"{edit}-cold")
        assert set(warm.warm_from) == base, "each warm run starts from a finished base run"
        assert (cold.warm_from == "").all()
    assert (load_runs(root / "sigma_J-warm").sigma_J == 65).all()
    assert list(load_runs(root / "footsteps-warm").root_forward) == pytest.approx([0.8, 0.8])
    # resumes: a second call runs nothing again and prints the same numbers
    assert main(argv) == 0
    again = capsys.readouterr().out.strip().splitlines()
    assert "0 run(s) done, 2 already done" in "\n".join(again)
    assert json.loads(again[-1])["warm_samples_to_cold_best"] == \
        result["warm_samples_to_cold_best"]


def test_an_unchained_sampler_is_refused(capsys):
    assert main(["bench", "retune", "--quick", "--sampler", "cma"]) == 2
    assert "expected a chained sampler" in capsys.readouterr().err
