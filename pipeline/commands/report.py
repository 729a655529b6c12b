"""``python -m pipeline report RUN_DIR``: render the run directory's HTML report.

Writes ``RUN_DIR/report/index.html``: one self-contained page (see ``docs/report.md``). Exit
codes: 0 written; 2 not a run directory (or a bad option).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", help="a run directory written by `python -m pipeline run`")
    parser.add_argument("--raw", action="store_true",
                        help="plot the recorded fitness curves without smoothing")
    parser.add_argument("--smooth", type=int, default=300, metavar="A",
                        help="half-width a (samples) of the triangular smoothing kernel, "
                             "thesis eq. 10.1 (default 300)")
    parser.add_argument("--renderer", choices=("auto", "mujoco", "skeleton"), default="auto",
                        help="pictures: MuJoCo offscreen (EGL, then OSMesa) with a skeleton "
                             "fallback (auto), MuJoCo only, or skeleton drawings only")
    parser.add_argument("--quiet", "-q", action="store_true", help="print only the result")


def run(args: argparse.Namespace) -> int:
    from pipeline.errors import StoreError
    from pipeline.lock import RunDirLock
    from reports import render_report

    if args.smooth < 1:
        print(f"error: --smooth: must be >= 1 sample, got {args.smooth}", file=sys.stderr)
        return 2

    def progress(message: str, fraction: float) -> None:
        if not args.quiet:
            print(f"[{fraction * 100:3.0f}%] {message}", flush=True)

    if not (Path(args.run_dir) / "runs.parquet").is_file():
        raise StoreError(f"{args.run_dir}: not a run directory (no runs.parquet)")
    with RunDirLock(args.run_dir):  # not while a driver writes the directory
        out = render_report(args.run_dir, raw=args.raw, smoothing=args.smooth,
                            renderer=args.renderer, progress_fn=progress)
    size = out.stat().st_size
    print(f"report: {out} ({size / 1e6:.2f} MB)")
    return 0
