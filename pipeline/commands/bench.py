"""``python -m pipeline bench NAME``: benchmarks that print ratios measured in one run.

Each benchmark is a module under ``pipeline.bench`` with ``add_arguments(parser)`` and
``run(args) -> int``; its last printed line is one JSON object with its key numbers.
"""

from __future__ import annotations

import argparse
import importlib

BENCHMARKS: dict[str, str] = {
    "eval": "evaluation cost vs bare mj_step on the stand -> crouch problem",
    "sampler": "samplers on synthetic and real landscapes; ask+tell cost",
    "scaling": "pipeline evaluations/s with 1 and 2 Ray workers",
    "optimizer": "the samplers on the real physics: best fitness by budget, per transition",
    "quality": "exported clips vs the crossfade on the shipping targets (docs/design.md)",
    "graph": "a whole transition graph at reduced scale: evals/s, idle share, full projection",
    "retune": "warm vs cold re-runs of an edited stand -> crouch (sigma_J, footsteps)",
    "thesis": "one of the thesis's six experiments: table, figure and report per case",
    "moving": "one transition (out of a walk by default) optimized per seed in process: "
              "falls, end-pose error, sliding vs the crossfade",
    "end-profile": "where an exported run's end treatment adds jerk and foot sliding",
    "character": "a character's own graph exported on its skeleton (manifests/robot-graph.toml): "
                 "seams against the crossfade, round trip, glTF-Validator, three.js",
    "soak": "a graph interrupted at random moments (SIGINT/SIGKILL of the driver, SIGKILL of "
            "a worker), resumed each time: is the store the uninterrupted one's",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="bench", metavar="NAME")
    sub.required = True
    for name, help_text in BENCHMARKS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        try:
            mod = importlib.import_module(_module(name))
        except ModuleNotFoundError as exc:
            if exc.name != _module(name):
                raise
            p.set_defaults(_bench_missing=True)
            continue
        mod.add_arguments(p)


def run(args: argparse.Namespace) -> int:
    if getattr(args, "_bench_missing", False):
        print(f"error: benchmark {args.bench!r} is not available in this build")
        return 2
    return importlib.import_module(_module(args.bench)).run(args)


def _module(name: str) -> str:
    """The module of benchmark ``name`` (a dash in the command is an underscore in Python)."""
    return f"pipeline.bench.{name.replace('-', '_')}"
