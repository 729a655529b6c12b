"""Which goal limits the best trajectory: its fitness split into one factor per goal.

The total fitness (eq. 8.6, 8.14) is a product of one factor per goal,

    f = prod_g exp(-1/2 mu_g / sigma_g^2),   g in {P, R, V, J, D},

so each factor (1 = the goal costs nothing) says how much fitness that goal keeps, and the
smallest factor is the goal that limits the trajectory most. A goal switched off
(sigma = inf) has factor 1 and is labelled "off".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from reports.data import finite
from reports.style import ACCENT, MUTED, figure_style, svg_of

GOALS: tuple[tuple[str, str, str, str], ...] = (
    # key, label, unit of mu, unit of sigma
    ("P", "joint positions", "m²", "m"),
    ("R", "root position", "m²", "m"),
    ("V", "velocities", "(m/s)²", "m/s"),
    ("J", "jerk", "(m/s³)²", "m/s³"),
    ("D", "vital collisions", "", ""),
)


@dataclass(frozen=True)
class GoalPart:
    key: str
    label: str
    mu: float
    sigma: float
    factor: float  # exp(-mu / (2 sigma^2)); 1 when off, NaN when unknown

    @property
    def off(self) -> bool:
        return math.isinf(self.sigma)


def goal_parts(row) -> list[GoalPart]:
    """The goal factors of a runs.parquet row (its best sample)."""
    parts = []
    for key, label, _, _ in GOALS:
        mu, sigma = float(row.get(f"best_mu_{key}", math.nan)), float(row.get(f"sigma_{key}"))
        if math.isinf(sigma):
            factor = 1.0
        elif finite(mu) and sigma > 0:
            factor = math.exp(-0.5 * mu / sigma ** 2)
        else:
            factor = math.nan
        parts.append(GoalPart(key, label, mu, sigma, factor))
    return parts


def limiting(parts: list[GoalPart]) -> GoalPart | None:
    """The goal with the smallest factor (None if no factor is known or all are 1)."""
    known = [p for p in parts if finite(p.factor) and not p.off]
    worst = min(known, key=lambda p: p.factor, default=None)
    return worst if worst is not None and worst.factor < 1.0 else None


def goal_chart(parts: list[GoalPart]) -> str:
    """Inline SVG: one horizontal bar per goal (its factor, 0..1), the limiting one accented."""
    import matplotlib.pyplot as plt

    worst = limiting(parts)
    with figure_style():
        fig, ax = plt.subplots(figsize=(3.9, 1.9))
        names = [f"{p.key}  {p.label}" for p in parts][::-1]
        values = [p.factor if finite(p.factor) else 0.0 for p in parts][::-1]
        colors = [ACCENT if p is worst else ("#cbd2d9" if p.off else "#52606d")
                  for p in parts][::-1]
        ax.barh(names, values, color=colors, height=0.62)
        for i, p in enumerate(parts[::-1]):
            text = "off" if p.off else (f"{p.factor:.3f}" if finite(p.factor) else "n/a")
            ax.text(min(values[i], 1.0) + 0.015, i, text, va="center", fontsize=8,
                    color=ACCENT if p is worst else MUTED)
        ax.set_xlim(0, 1.18)
        ax.set_xticks([0, 0.5, 1.0])
        ax.set_xlabel("fitness factor kept (1 = goal costs nothing)")
        ax.grid(axis="y", visible=False)
        ax.tick_params(axis="y", length=0)
        return svg_of(fig)
