"""The report's fixed look: one matplotlib style, one colour per sampler, figure -> inline SVG.

Every figure is drawn inside ``figure_style()`` so plots look the same on every machine
(no user matplotlibrc), and ``svg_of(fig)`` returns standalone ``<svg>`` markup with text kept
as text (small, searchable) and element ids salted per figure, so several inline SVGs on one
page never share a clip-path id.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import re
from typing import Iterator

# Okabe-Ito colours (safe for the common colour-vision deficiencies), one per sampler.
SAMPLER_COLORS: dict[str, str] = {
    "sequential": "#0072B2",
    "independent": "#E69F00",
    "restart-best": "#009E73",
    "cma": "#CC79A7",
    "cma-warm": "#882255",
    "random": "#7f7f7f",
}
EXTRA_COLORS = ("#D55E00", "#56B4E9", "#F0E442", "#000000")
SAMPLER_ORDER = ("sequential", "independent", "restart-best", "cma", "cma-warm", "random")
INK, MUTED, GRID, ACCENT = "#1f2933", "#6b7785", "#e3e7ec", "#c2410c"

MPL_STYLE: dict[str, object] = {
    "figure.dpi": 100,
    "savefig.dpi": 100,
    "figure.facecolor": "white",
    "axes.facecolor": "white",
    "axes.edgecolor": "#9aa5b1",
    "axes.linewidth": 0.8,
    "axes.grid": True,
    "axes.grid.which": "both",
    "grid.color": GRID,
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.titlesize": 11,
    "axes.titleweight": "bold",
    "axes.labelsize": 9.5,
    "axes.labelcolor": INK,
    "axes.titlecolor": INK,
    "xtick.color": MUTED,
    "ytick.color": MUTED,
    "xtick.labelsize": 8.5,
    "ytick.labelsize": 8.5,
    "legend.fontsize": 9.5,
    "legend.frameon": False,
    "font.family": "sans-serif",
    "font.sans-serif": ["DejaVu Sans", "Arial", "Helvetica", "sans-serif"],
    "font.size": 9,
    "lines.linewidth": 1.8,
    "svg.fonttype": "none",
    "path.simplify": True,
}

_salt = itertools.count()


def sampler_color(name: str, others: list[str] | None = None) -> str:
    """The sampler's fixed colour; unknown samplers get the extra colours in order."""
    if name in SAMPLER_COLORS:
        return SAMPLER_COLORS[name]
    unknown = [s for s in (others or [name]) if s not in SAMPLER_COLORS]
    i = unknown.index(name) if name in unknown else 0
    return EXTRA_COLORS[i % len(EXTRA_COLORS)]


def sampler_sort_key(name: str) -> tuple[int, str]:
    """Known samplers in SAMPLER_ORDER, then the others alphabetically."""
    return (SAMPLER_ORDER.index(name) if name in SAMPLER_ORDER else len(SAMPLER_ORDER), name)


@contextlib.contextmanager
def figure_style() -> Iterator[None]:
    """Agg backend and the fixed rcParams for the duration of the block."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    with plt.rc_context(MPL_STYLE):
        yield


def svg_of(fig) -> str:
    """``fig`` as inline ``<svg>`` markup (XML prolog and DOCTYPE removed); closes the figure."""
    import matplotlib
    import matplotlib.pyplot as plt

    buf = io.StringIO()
    with matplotlib.rc_context({"svg.hashsalt": f"fig{next(_salt)}"}):
        fig.savefig(buf, format="svg", bbox_inches="tight", pad_inches=0.05,
                    metadata={"Date": None, "Creator": None})
    plt.close(fig)
    text = buf.getvalue()
    start = text.find("<svg")
    svg = text[start:] if start >= 0 else text
    # scale down with the page but never above the natural size (1 pt = 4/3 CSS px)
    match = re.search(r'<svg[^>]*? width="([0-9.]+)pt" height="[^"]*"', svg)
    natural = float(match.group(1)) * 4 / 3 if match else 800.0
    return re.sub(r'<svg([^>]*?) width="[^"]*" height="[^"]*"',
                  rf'<svg\1 class="plot" style="max-width:{natural:.0f}px"', svg, count=1)
