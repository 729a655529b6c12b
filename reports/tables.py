"""The sampler comparison: curve aggregation over repeats and the per-step table (docs/report.md).

Groups: one *panel* per (schedule, transition, step), one *series* per sampler in it, made of
the repeats' runs. A run's curve is its ``best_so_far`` column in sample-index order; curves of
unequal length (a run cut short) are padded with their last value to the longest, since the
best so far does not change after the last sample.

Table columns, per panel and sampler:
- ``final_best``: mean over the ok runs of the last best-so-far value;
- ``reach``: samples the sampler's *mean* curve (raw, not smoothed) needed to reach the
  ``independent`` sampler's mean final best in the same panel, counted as sample index + 1
  (so the initial guess alone is 1 sample); None = not reached, and the whole column is None
  where the panel has no independent runs;
- ``evals_per_s``: mean of the runs' ``evals_per_s`` (ok runs);
- ``failed``: runs with status ``failed``;
- ``p_thesis``: the two-sided Mann-Whitney U test's p-value between the final bests of the
  thesis's two samplers (``sequential``, ``independent``) in the panel, the same on every row
  (NaN unless both have at least 2 runs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from pipeline.motion.run_status import COMPLETED

from reports.style import sampler_sort_key

BASELINE = "independent"
THESIS_PAIR = ("sequential", "independent")
REACH_RTOL = 1e-12  # the baseline's own mean reaches its final value despite rounding


@dataclass(frozen=True)
class Series:
    """One sampler's repeats in a panel: ``curves`` (repeats, n) best-so-far values."""

    sampler: str
    run_ids: tuple[str, ...]
    curves: np.ndarray
    failed: int
    evals_per_s: float

    @property
    def mean(self) -> np.ndarray:
        return self.curves.mean(axis=0)

    def quantiles(self) -> tuple[np.ndarray, np.ndarray]:
        """Interquartile band (25th, 75th percentile over repeats), each (n,)."""
        return tuple(np.percentile(self.curves, [25, 75], axis=0))  # type: ignore[return-value]


@dataclass(frozen=True)
class Panel:
    """One schedule step of one transition: its value, samplers and random-sample count."""

    schedule: str
    transition: str
    step: int
    vary: str
    value: float
    random_samples: int
    series: tuple[Series, ...]


def stack_curves(curves: list[np.ndarray]) -> np.ndarray:
    """(k, n_max) array of 1-D curves, each padded with its last value; (0, 0) if empty."""
    curves = [np.asarray(c, float) for c in curves if len(c)]
    if not curves:
        return np.zeros((0, 0))
    n = max(len(c) for c in curves)
    return np.stack([np.concatenate([c, np.full(n - len(c), c[-1])]) for c in curves])


def build_panels(runs: pd.DataFrame, curves: dict[str, np.ndarray]) -> list[Panel]:
    """Panels from runs.parquet and the curves, in the manifest's order (first run_order of each
    (schedule, transition), then step)."""
    panels = []
    keys = ["schedule", "transition", "step"]
    if "run_order" not in runs:
        runs = runs.assign(run_order=np.arange(len(runs)))
    first = runs.groupby(["schedule", "transition"])["run_order"].transform("min")
    runs = runs.assign(_first=first).sort_values(["_first", "step", "run_order"], kind="stable")
    for (schedule, transition, step), g in runs.groupby(keys, sort=False):
        series = []
        for sampler in sorted(g["sampler"].unique(), key=sampler_sort_key):
            s = g[g["sampler"] == sampler]
            # a no_transition run sampled to the end: its curve counts like an ok run's
            ok = s[s["status"].isin(COMPLETED) & s["run_id"].isin(list(curves))]
            rate = ok["evals_per_s"].to_numpy(float)
            rate = rate[np.isfinite(rate)]
            series.append(Series(
                sampler=str(sampler), run_ids=tuple(ok["run_id"]),
                curves=stack_curves([curves[r] for r in ok["run_id"]]),
                failed=int((s["status"] == "failed").sum()),
                evals_per_s=float(rate.mean()) if len(rate) else math.nan))
        first = g.iloc[0]
        panels.append(Panel(str(schedule), str(transition), int(step), str(first["vary"]),
                            float(first["value"]), int(first["random_samples"]), tuple(series)))
    return panels


def samples_to_reach(mean_curve: np.ndarray, target: float) -> int | None:
    """Samples (index + 1) until ``mean_curve`` first reaches ``target``; None if never."""
    if not len(mean_curve) or not math.isfinite(target):
        return None
    hit = np.nonzero(mean_curve >= target - REACH_RTOL * abs(target))[0]
    return int(hit[0]) + 1 if len(hit) else None


@dataclass(frozen=True)
class TableRow:
    sampler: str
    runs_ok: int
    final_best: float
    final_q25: float
    final_q75: float
    reach: int | None
    evals_per_s: float
    failed: int
    p_thesis: float = math.nan


def mann_whitney_p(a, b) -> float:
    """Two-sided Mann-Whitney U p-value of the samples ``a`` and ``b`` (NaN if either has
    fewer than 2 values; 1 if all values are one and the same)."""
    from scipy.stats import mannwhitneyu

    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or len(b) < 2:
        return math.nan
    if np.all(a == a[0]) and np.all(b == a[0]):
        return 1.0  # no difference at all (scipy's normal approximation divides by 0)
    return float(mannwhitneyu(a, b, alternative="two-sided").pvalue)


def panel_table(panel: Panel) -> tuple[list[TableRow], float]:
    """The table rows of a panel and the baseline's mean final best (NaN without baseline)."""
    base = next((s for s in panel.series if s.sampler == BASELINE and s.curves.size), None)
    target = float(base.curves[:, -1].mean()) if base is not None else math.nan
    finals_of = {s.sampler: s.curves[:, -1] for s in panel.series if s.curves.size}
    p = mann_whitney_p(*(finals_of.get(name, []) for name in THESIS_PAIR))
    rows = []
    for s in panel.series:
        finals = s.curves[:, -1] if s.curves.size else np.array([])
        q25, q75 = np.percentile(finals, [25, 75]) if len(finals) else (math.nan, math.nan)
        rows.append(TableRow(
            sampler=s.sampler, runs_ok=len(finals),
            final_best=float(finals.mean()) if len(finals) else math.nan,
            final_q25=float(q25), final_q75=float(q75),
            reach=samples_to_reach(s.mean, target) if s.curves.size else None,
            evals_per_s=s.evals_per_s, failed=s.failed, p_thesis=p))
    return rows, target
