"""The benchmarks' progress lines (only the CLI prints: the benchmarks are CLI commands)."""

from __future__ import annotations

import time


def progress_printer(label: str = "", *, every_s: float = 30.0):
    """A ``progress_fn`` for ``run_manifest`` that prints a line at most every ``every_s``
    seconds: runs and evaluations done, evaluations per second and the ETA."""
    last = [time.monotonic() - every_s]
    prefix = f"  {label}: " if label else "  "

    def report(p) -> None:
        now = time.monotonic()
        if now - last[0] < every_s:
            return
        last[0] = now
        eta = f"{p.eta_s / 60:.0f} min" if p.eta_s < float("inf") else "?"
        print(f"{prefix}runs {p.runs_done}/{p.runs_total}, {p.evals_done:,}/{p.evals_total:,} "
              f"evaluations, {p.evals_per_s:.1f}/s, ETA {eta}", flush=True)
    return report
