"""The size options every command that loads a manifest shares: ``--scale`` and its two parts.

``--scale F`` multiplies budgets (samples per run), random samples and repeats together, as
always; ``--budget-scale F`` multiplies only the budget per run and its random samples;
``--repeats N`` sets every schedule's (and the defaults') repeats and keeps the budget per run,
e.g. the thesis's 4000 samples with 2 repeats instead of 15. They combine (``--scale`` first).
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_scale_arguments(parser: argparse.ArgumentParser, *, scale_default: float = 1.0,
                        scale_help: str | None = None) -> None:
    """``--scale``, ``--budget-scale`` and ``--repeats`` on ``parser``."""
    parser.add_argument("--scale", type=float, default=scale_default, metavar="F",
                        help=scale_help or "multiply budgets, random samples and repeats by F "
                        "(rounded, >= 1)")
    parser.add_argument("--budget-scale", type=float, default=1.0, metavar="F",
                        help="multiply only the budget per run and its random samples by F")
    parser.add_argument("--repeats", type=int, default=None, metavar="N",
                        help="run every schedule N times, the budget per run kept")


def scale_options(args: argparse.Namespace) -> dict:
    """``load_manifest`` keyword arguments of the parsed options."""
    return {"scale": args.scale, "budget_scale": args.budget_scale, "repeats": args.repeats}


def scale_suffix(manifest) -> str:
    """The run directory's default name suffix: ``-x<F>`` for ``--scale`` (as before),
    ``-b<F>`` for ``--budget-scale``, ``-r<N>`` for ``--repeats``; "" when none applies."""
    out = f"-x{manifest.scale:g}" if manifest.scale != 1 else ""
    out += f"-b{manifest.budget_scale:g}" if manifest.budget_scale != 1 else ""
    return out + (f"-r{manifest.repeats_set}" if manifest.repeats_set else "")


def scale_flags(meta: dict) -> str:
    """The command-line flags that reproduce a run's recorded sizes (``scale``,
    ``budget_scale``, ``repeats`` of manifest.resolved.toml's [pipeline] or versions.json)."""
    flags = ""
    for key, flag, neutral in (("scale", "--scale", 1.0), ("budget_scale", "--budget-scale", 1.0),
                               ("repeats", "--repeats", 0)):
        value = float(meta.get(key, neutral) or neutral)
        if value != neutral:
            flags += f" {flag} {value:g}"
    return flags


def default_out(manifest) -> Path:
    """``runs/<name><scale_suffix>``."""
    return Path("runs") / (manifest.name + scale_suffix(manifest))
