"""The thesis comparison table of a run directory: per schedule step and sampler.

Columns of ``COLUMNS`` (one row per (schedule, transition, step, sampler)):

- ``final_mean`` / ``final_q25`` / ``final_q75``: the mean and interquartile range over repeats
  of the best fitness after the whole run (its last best-so-far value);
- ``reach``: samples (index + 1) the sampler's mean raw curve needed to reach the
  ``independent`` sampler's mean final best in the same step (empty: not reached);
- ``p_mannwhitney``: the two-sided Mann-Whitney U test's p-value between the final bests of the
  thesis's two samplers (``sequential`` and ``independent``) in that step, the same on both
  rows of the step and on every other sampler's row (empty when a side has fewer than 2 runs).

The numbers are those of the report's sampler section (``reports.tables``, where the test is
computed with ``scipy.stats.mannwhitneyu``), read from the
store, so an interrupted and resumed run gives the same table as an uninterrupted one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

THESIS_SAMPLERS = ("sequential", "independent")  # reports.tables.THESIS_PAIR
COLUMNS = ("schedule", "transition", "step", "vary", "value", "sampler", "runs", "final_mean",
           "final_q25", "final_q75", "reach", "p_mannwhitney")


def table_frame(runs: pd.DataFrame, curves: dict[str, np.ndarray]) -> pd.DataFrame:
    """The table (``COLUMNS``) from ``runs.parquet`` and run_id -> best-so-far curve."""
    from reports.tables import build_panels, panel_table

    rows = []
    for panel in build_panels(runs, curves):
        for r in panel_table(panel)[0]:
            rows.append((panel.schedule, panel.transition, panel.step, panel.vary, panel.value,
                         r.sampler, r.runs_ok, r.final_best, r.final_q25, r.final_q75,
                         r.reach, r.p_thesis))
    frame = pd.DataFrame(rows, columns=list(COLUMNS))
    return frame.astype({"reach": "Int64"})


def read_table(run_dir: str | Path) -> pd.DataFrame:
    """The table of a run directory (its runs.parquet and curves)."""
    from reports.data import load_run_dir

    data = load_run_dir(run_dir)
    return table_frame(data.runs, data.curves)


def write_csv(frame: pd.DataFrame, path: Path) -> None:
    """The table as CSV (floats with 6 significant digits, empty cells for missing values),
    written atomically."""
    from pipeline.atomic import atomic_write_bytes

    text = frame.to_csv(index=False, float_format="%.6g", na_rep="")
    atomic_write_bytes(path, text.encode("utf-8"))


def step_ratios(frame: pd.DataFrame, sampler: str = THESIS_SAMPLERS[0]) -> dict[str, float]:
    """``"<schedule> <vary>=<value>"`` -> mean final best of ``sampler`` / of independent."""
    out = {}
    for (schedule, step), g in frame.groupby(["schedule", "step"], sort=False):
        by = g.set_index("sampler").final_mean
        if sampler in by and "independent" in by and by["independent"] > 0:
            key = f"{schedule} {g.vary.iloc[0]}={g.value.iloc[0]:g}"
            out[key] = round(float(by[sampler] / by["independent"]), 4)
    return out
