"""Sampler-table maths, goal factors and health on small hand-built frames."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from reports.curves import curves_figure, series_lines, value_label
from reports.goalparts import goal_chart, goal_parts, limiting
from reports.tables import build_panels, panel_table, samples_to_reach, stack_curves


def _runs(rows: list[dict]) -> pd.DataFrame:
    base = {"schedule": "s", "transition": "a-b", "vary": "sigma.J", "random_samples": 2,
            "status": "ok", "evals_per_s": 10.0}
    return pd.DataFrame([{**base, **r} for r in rows])


def _frame():
    runs = _runs([
        {"run_id": "i0", "step": 0, "value": 200.0, "sampler": "independent", "evals_per_s": 8.0},
        {"run_id": "i1", "step": 0, "value": 200.0, "sampler": "independent", "evals_per_s": 12.0},
        {"run_id": "s0", "step": 0, "value": 200.0, "sampler": "sequential"},
        {"run_id": "s1", "step": 0, "value": 200.0, "sampler": "sequential", "status": "failed",
         "evals_per_s": math.nan},
        {"run_id": "r0", "step": 0, "value": 200.0, "sampler": "random"},
    ])
    curves = {"i0": np.array([0.1, 0.2, 0.4, 0.4]), "i1": np.array([0.1, 0.3, 0.3, 0.6]),
              "s0": np.array([0.2, 0.5, 0.5, 0.7]), "r0": np.array([0.1, 0.1, 0.1, 0.2])}
    return runs, curves


def test_panel_table_numbers():
    runs, curves = _frame()
    (panel,) = build_panels(runs, curves)
    assert [s.sampler for s in panel.series] == ["sequential", "independent", "random"]
    rows, target = panel_table(panel)
    assert target == pytest.approx(0.5)  # mean of 0.4 and 0.6
    by = {r.sampler: r for r in rows}
    assert by["independent"].final_best == pytest.approx(0.5)
    assert by["independent"].reach == 4  # mean curve 0.1, 0.25, 0.35, 0.5
    assert by["sequential"].reach == 2  # 0.5 at index 1
    assert by["sequential"].failed == 1 and by["sequential"].runs_ok == 1
    assert by["random"].reach is None
    assert by["independent"].evals_per_s == pytest.approx(10.0)


def test_no_baseline_means_no_reach():
    runs, curves = _frame()
    runs = runs[runs["sampler"] != "independent"]
    rows, target = panel_table(build_panels(runs, curves)[0])
    assert math.isnan(target) and all(r.reach is None for r in rows)


def test_samples_to_reach_and_padding():
    assert samples_to_reach(np.array([0.1, 0.2, 0.3]), 0.2) == 2
    assert samples_to_reach(np.array([0.1, 0.2]), 0.5) is None
    stacked = stack_curves([np.array([1.0, 2.0]), np.array([1.0, 2.0, 3.0])])
    np.testing.assert_allclose(stacked, [[1, 2, 2], [1, 2, 3]])


def test_curve_lines_smoothed_and_raw():
    runs, curves = _frame()
    panel = build_panels(runs, curves)[0]
    s = panel.series[1].curves
    x, mean, lo, hi = series_lines(s, smoothing=None)
    assert x[0] == 1 and x[-1] == 4 and mean[-1] == pytest.approx(0.5)
    xs, ms, _, _ = series_lines(s, smoothing=2)
    assert len(xs) == 4 and ms[-1] < 0.5  # the kernel pulls the end down
    raw_svg = curves_figure([panel], smoothing=None)
    smooth_svg = curves_figure([panel], smoothing=2)
    for svg in (raw_svg, smooth_svg):
        assert svg.startswith("<svg") and "σJ = 200" in svg and "independent" in svg
    assert value_label("", math.nan) == "single run"


def test_goal_factors_and_the_limiting_goal():
    row = {"best_mu_P": 0.02, "best_mu_R": 0.0, "best_mu_V": 0.5, "best_mu_J": 100.0,
           "best_mu_D": 0.0, "sigma_P": 0.2, "sigma_R": math.inf, "sigma_V": 0.4,
           "sigma_J": 100.0, "sigma_D": 1.0}
    parts = goal_parts(row)
    by = {p.key: p for p in parts}
    assert by["P"].factor == pytest.approx(math.exp(-0.5 * 0.02 / 0.04))
    assert by["R"].off and by["R"].factor == 1.0
    assert limiting(parts).key == "V"
    total = math.prod(p.factor for p in parts)
    assert total == pytest.approx(math.exp(-0.5 * (0.5 + 0.5 / 0.16 + 0.01)))
    assert "<svg" in goal_chart(parts)
