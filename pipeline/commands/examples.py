"""``python -m pipeline examples DIR``: copy the example manifests and clip files out of the
package, so an install (no checkout) runs the README's commands from ``DIR``.

Writes ``DIR/manifests/*.toml`` (quickstart, graph, studio graph, the thesis's cases, the
benchmark manifests) and ``DIR/examples/clips/`` (the two clip files the studio graph and the
moving manifests reference, with their credits), the layout of the checkout, so the manifests'
relative clip paths hold: ``cd DIR && python -m pipeline run manifests/quickstart.toml``. The
built-in clips (``stand``, ``crouch``, ``walk``) and the rig stay in the package, named by the
manifests. Refuses, writing nothing, when any file it would write exists (exit 2).
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dir", nargs="?", default=".",
                        help="folder to copy manifests/ and examples/clips/ into (default: .)")


def example_files() -> list[tuple[Path, Path]]:
    """(packaged file, path relative to DIR) of every file ``examples`` copies."""
    from pipeline.paths import builtin_clips_dir, examples_dir, manifests_dir, project_root

    root = project_root()
    files = [p for p in sorted(manifests_dir().rglob("*.toml"))
             if builtin_clips_dir() not in p.parents]
    files += [p for p in sorted(examples_dir().iterdir()) if p.is_file()]
    return [(p, p.relative_to(root)) for p in files]


def copy_examples(dest: Path) -> list[Path]:
    """Copy ``example_files()`` under ``dest``; returns the written paths. Raises
    ``ConfigError`` (nothing written) when one of them exists already."""
    from pipeline.errors import ConfigError

    files = example_files()
    existing = [rel for _, rel in files if (dest / rel).exists()]
    if existing:
        raise ConfigError(f"exists ({len(existing)} of the {len(files)} example files do); "
                          "choose a folder without them", source=str(dest / existing[0]))
    written = []
    for src, rel in files:
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, dest / rel)
        written.append(dest / rel)
    return written


def run(args: argparse.Namespace) -> int:
    dest = Path(args.dir)
    written = copy_examples(dest)
    n_manifests = sum(p.suffix == ".toml" for p in written)
    print(f"wrote {n_manifests} manifests to {dest / 'manifests'} and "
          f"{len(written) - n_manifests} clip files to {dest / 'examples' / 'clips'}")
    where = "" if dest.resolve() == Path.cwd().resolve() else f"cd {dest} && "
    print(f"next: {where}python -m pipeline run manifests/quickstart.toml --scale 0.1")
    return 0
