"""The thesis's figure of one case (figures 10.1-10.7), drawn from a run directory, as PNG.

The layout of the thesis's figures: one axes per schedule (case 1 has three, the others one),
x = samples evaluated in the run (0 .. 4000), y = the best fitness so far, averaged over the
repeats and smoothed with eq. 10.1 (a = 300, ``reports.smoothing``), on a log scale; one colour
per schedule step, the ``sequential`` sampler solid, ``independent`` dashed, any other sampler
dotted; a grey band over the uniform random samples at the start of each run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

LINESTYLES = {"sequential": "-", "independent": "--"}


def write_png(run_dir: str | Path, path: Path, *, title: str = "", dpi: int = 110) -> None:
    """Draw the figure of ``run_dir`` into ``path`` (PNG, written atomically)."""
    import io

    from pipeline.atomic import atomic_write_bytes

    fig = draw(run_dir, title=title)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    import matplotlib.pyplot as plt

    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def draw(run_dir: str | Path, *, title: str = ""):
    """The matplotlib figure: one axes per schedule of the run directory's panels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from reports.data import load_run_dir
    from reports.tables import build_panels

    data = load_run_dir(run_dir)
    panels = build_panels(data.runs, data.curves)
    schedules = list(dict.fromkeys(p.schedule for p in panels))
    n = max(1, len(schedules))
    fig, axes = plt.subplots(1, n, figsize=(7.2 * n, 4.8), squeeze=False)
    for ax, schedule in zip(axes[0], schedules):
        _draw_schedule(ax, [p for p in panels if p.schedule == schedule], schedule)
    if title:
        import textwrap

        fig.suptitle("\n".join(textwrap.wrap(title, 40 + 60 * n)), fontsize=10)
    fig.tight_layout()
    return fig


def _draw_schedule(ax, panels: list, schedule: str) -> None:
    """The smoothed mean curves of one schedule's steps on a log axis."""
    from reports.curves import value_label
    from reports.smoothing import THESIS_WIDTH, smooth

    colors = [f"C{k % 10}" for k in range(len(panels))]
    n_max = 1
    for color, panel in zip(colors, panels):
        for series in panel.series:
            if not series.curves.size:
                continue
            y = np.maximum(smooth(series.mean, THESIS_WIDTH), 1e-9)
            x = np.arange(1, len(y) + 1)
            n_max = max(n_max, len(y))
            label = f"{value_label(panel.vary, panel.value)} · {series.sampler}"
            ax.plot(x, y, LINESTYLES.get(series.sampler, ":"), color=color, lw=1.4,
                    label=label)
    if panels and panels[0].random_samples:
        ax.axvspan(0, panels[0].random_samples, color="0.9", zorder=0)
    ax.set_yscale("log")
    ax.set_xlim(0, n_max)
    ax.set_xlabel("samples evaluated")
    ax.set_ylabel(f"best fitness (mean, smoothed a = {THESIS_WIDTH})")
    ax.set_title(schedule, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="lower right")
