"""Fitness-curve figures like the thesis's 10.1-10.7: one figure per (schedule, transition),
one panel per schedule step, one line per sampler.

Each line is the mean over repeats of the best-so-far fitness against samples evaluated, with
the interquartile band (25th-75th percentile over repeats) shaded; the y axis is logarithmic.
Smoothed (default): the mean and both band edges are smoothed with eq. 10.1
(``reports.smoothing``). Raw: the step curves as recorded. The random-sample phase after each
reset is shaded grey. Values <= 0 (a run whose samples were all discarded) cannot sit on a log
axis: they are clipped to a floor four decades under the largest value plotted.
"""

from __future__ import annotations

import math

import numpy as np

from reports.smoothing import smooth
from reports.style import GRID, MUTED, figure_style, sampler_color, svg_of
from reports.tables import Panel

MAX_POINTS = 700  # per line: more adds bytes, not information, at the figure's width
DECADES = 4.0
SIGMA_LABELS = {"sigma.P": "σP", "sigma.R": "σR", "sigma.V": "σV", "sigma.J": "σJ",
                "sigma.D": "σD", "heading": "heading", "footsteps": "footsteps",
                "root_offset.forward": "forward", "root_offset.left": "left"}


def value_label(vary: str, value: float) -> str:
    """Panel title, e.g. ``σJ = 200``; ``single run`` for the pseudo-schedule."""
    if not vary or not math.isfinite(value):
        return "single run"
    unit = {"heading": "°", "root_offset.forward": " m", "root_offset.left": " m"}.get(vary, "")
    return f"{SIGMA_LABELS.get(vary, vary)} = {value:g}{unit}"


def _thin(x: np.ndarray, *ys: np.ndarray) -> tuple[np.ndarray, ...]:
    """At most MAX_POINTS evenly spaced points (first and last kept)."""
    if len(x) <= MAX_POINTS:
        return (x, *ys)
    idx = np.unique(np.linspace(0, len(x) - 1, MAX_POINTS).round().astype(int))
    return (x[idx], *(y[idx] for y in ys))


def _changes(x: np.ndarray, *ys: np.ndarray) -> tuple[np.ndarray, ...]:
    """Only the points where any curve changes (plus the last): exact for step plots."""
    if len(x) < 3:
        return (x, *ys)
    keep = np.zeros(len(x), bool)
    keep[0] = keep[-1] = True
    for y in ys:
        keep[1:] |= np.diff(y) != 0
    return (x[keep], *(y[keep] for y in ys))


def series_lines(curves: np.ndarray, *, smoothing: int | None) -> tuple[np.ndarray, ...]:
    """(x, mean, q25, q75) for a (repeats, n) curve array; x = samples evaluated (1..n)."""
    x = np.arange(1, curves.shape[1] + 1, dtype=float)
    mean = curves.mean(axis=0)
    q25, q75 = np.percentile(curves, [25, 75], axis=0)
    if smoothing:
        mean, q25, q75 = (smooth(v, smoothing) for v in (mean, q25, q75))
        return _thin(x, mean, q25, q75)
    return _changes(x, mean, q25, q75)


def curves_figure(panels: list[Panel], *, smoothing: int | None, title: str = "") -> str:
    """Inline SVG of the panels (same schedule and transition), up to 3 per row, shared log y."""
    import matplotlib.pyplot as plt

    with figure_style():
        cols = min(3, len(panels))
        rows = math.ceil(len(panels) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(4.1 * cols + 0.5, 2.9 * rows + 0.5),
                                 sharey=True, squeeze=False)
        samplers = [s.sampler for p in panels for s in p.series]
        top = max((float(np.max(s.curves)) for p in panels for s in p.series if s.curves.size),
                  default=1.0)
        floor = max(top, 1e-300) * 10 ** -DECADES
        for ax, panel in zip(axes.flat, panels):
            _draw_panel(ax, panel, smoothing, floor, samplers)
        for ax in list(axes.flat)[len(panels):]:
            ax.set_visible(False)
        for ax in axes[:, 0]:
            ax.set_ylabel("best fitness so far (log)")
        _log_ticks(axes.flat[0])
        legend: dict = {}
        for ax in axes.flat:
            for h, lab in zip(*ax.get_legend_handles_labels()):
                legend.setdefault(lab, h)
        handles, labels = list(legend.values()), list(legend)
        fig.legend(handles, labels, loc="upper center", ncol=max(1, len(labels)),
                   bbox_to_anchor=(0.5, 1.0 + 0.02 / rows), columnspacing=1.6)
        if title:
            fig.suptitle(title, y=1.0 + 0.1 / rows, fontsize=11, fontweight="bold")
        fig.tight_layout(rect=(0, 0, 1, 1 - 0.08 / rows))
        return svg_of(fig)


def _log_ticks(ax) -> None:
    """Plain decimal tick labels on the shared log axis; minor ones too within a decade."""
    from matplotlib.ticker import FuncFormatter, NullFormatter

    lo, hi = ax.get_ylim()
    # enough significant digits that neighbouring ticks read differently
    digits = 3 if not (lo > 0 and hi > lo) else max(3, 2 + math.ceil(-math.log10((hi - lo) / hi)))
    label = FuncFormatter(lambda v, _: f"{v:.{min(digits, 8)}g}")
    ax.yaxis.set_major_formatter(label)
    span = hi / lo if lo > 0 else math.inf
    if span < 10:
        ax.yaxis.set_minor_formatter(label)
    elif span < 1000:  # label the 2x and 5x minor ticks of a few decades
        ax.yaxis.set_minor_formatter(FuncFormatter(
            lambda v, _: f"{v:.3g}" if round(v / 10 ** math.floor(math.log10(v))) in (2, 5)
            else ""))
    else:
        ax.yaxis.set_minor_formatter(NullFormatter())


def _draw_panel(ax, panel: Panel, smoothing: int | None, floor: float,
                samplers: list[str]) -> None:
    n = max((s.curves.shape[1] for s in panel.series if s.curves.size), default=0)
    if panel.random_samples > 0 and n:
        ax.axvspan(1, min(panel.random_samples, n), color=GRID, alpha=0.55, lw=0, zorder=0)
        ax.text(0.01, 0.02, "random", transform=ax.transAxes, color=MUTED, fontsize=7.5)
    for k, s in enumerate(panel.series):
        if not s.curves.size:
            continue
        x, mean, lo, hi = series_lines(s.curves, smoothing=smoothing)
        mean, lo, hi = (np.maximum(v, floor) for v in (mean, lo, hi))
        color = sampler_color(s.sampler, samplers)
        step = None if smoothing else "post"
        ax.fill_between(x, lo, hi, color=color, alpha=0.18, lw=0, step=step)
        # earlier samplers drawn wider underneath, so identical curves stay visible
        ax.plot(x, mean, color=color, label=s.sampler, lw=max(1.4, 3.0 - 0.7 * k),
                drawstyle="steps-post" if step else "default", zorder=2 + k)
    ax.set_yscale("log")
    ax.set_title(value_label(panel.vary, panel.value))
    ax.set_xlabel("samples evaluated")
    if n:
        ax.set_xlim(1, n)
