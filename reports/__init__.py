"""HTML comparison reports from a run directory (docs/report.md).

``render_report(run_dir, *, raw=False, smoothing=300, renderer="auto", progress_fn=None)``
writes ``run_dir/report/index.html``: one self-contained page (inline SVG plots, images as data
URIs, no scripts, no external fonts) with, per transition, the best clip's filmstrips and
animated preview beside the crossfade baseline and both clips' motion metrics, the goal parts
of the best trajectory; per schedule, the thesis-style fitness curves and the sampler table;
and the run's health. The package reads only the run directory (plus the rig and source clips
to rebuild motions) and never imports Ray.
"""

from __future__ import annotations

__all__ = ["ReportError", "render_report"]


def render_report(run_dir, *, raw: bool = False, smoothing: int = 300, renderer: str = "auto",
                  progress_fn=None):
    """Write ``run_dir/report/index.html``; returns its ``Path`` (see ``reports.page``)."""
    from reports.page import render_report as _render

    return _render(run_dir, raw=raw, smoothing=smoothing, renderer=renderer,
                   progress_fn=progress_fn)


def __getattr__(name: str):
    if name == "ReportError":
        from reports.data import ReportError

        return ReportError
    raise AttributeError(name)
