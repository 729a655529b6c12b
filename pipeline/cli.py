"""``python -m pipeline <command>``: the sub-command registry.

Each command lives in its own module under ``pipeline.commands`` with two functions,
``add_arguments(parser)`` and ``run(args) -> int`` (the exit code). Modules are imported only
at parser build time, so a command module keeps its heavy imports (Ray, matplotlib, mujoco)
inside ``run`` and ``--help`` stays fast. Only the CLI prints; library code reports through callbacks.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from pipeline.commands.bench import BENCHMARKS
from pipeline.errors import PipelineError

# command name -> (module under pipeline.commands, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "evaluate": ("evaluate", "evaluate one transition's initial guess and print its goal parts"),
    "bench": ("bench", f"run a benchmark ({', '.join(BENCHMARKS)}) and print its numbers"),
    "validate": ("validate", "check a manifest and print what it would run"),
    "run": ("run", "run a manifest on Ray into a run directory"),
    "export": ("export", "export a run directory's best clips as GLB/BVH"),
    "report": ("report", "render a run directory's HTML report"),
    "clip-info": ("clip_info", "describe a clip file (BVH, glTF/GLB) and its mapping onto the rig"),
    "check": ("check", "verify a run directory's files against runs.parquet (read-only)"),
    "examples": ("examples", "copy the example manifests and clip files into a folder"),
}


class Parser(argparse.ArgumentParser):
    """argparse with its errors in the tool's form: one ``error:`` line naming the command
    and the argument, exit code 2 (argparse prints the usage and a ``prog: error:`` line)."""

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="python -m pipeline",
        description="Physically simulated transition animations between character clips.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        try:
            mod = importlib.import_module(f"pipeline.commands.{module}")
        except ModuleNotFoundError as exc:
            if exc.name != f"pipeline.commands.{module}":
                raise
            p.set_defaults(_missing=True)
            continue
        mod.add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_missing", False):
        print(f"error: command {args.command!r} is not available in this build", file=sys.stderr)
        return 2
    mod = importlib.import_module(f"pipeline.commands.{args._module}")
    try:
        return int(mod.run(args) or 0)
    except PipelineError as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        return exc.exit_code
    except OSError as exc:  # the machine refused (disk full, permission denied, ...)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def one_line(exc: BaseException) -> str:
    """An error message on one line (a library's multi-line message joined)."""
    return " ".join(str(exc).split()) or type(exc).__name__


if __name__ == "__main__":
    sys.exit(main())
