"""``python -m pipeline export RUN_DIR``: (re-)export a run directory's best clips.

Writes ``RUN_DIR/clips/<transition>/`` with ``transition.glb``/``.bvh``, the stitched
``preview.glb``/``.bvh`` and ``transition.json`` (see ``pipeline.export``); with ``--variants``
also the best clip of every schedule step, ``clips/<transition>/variants/<vary>=<value>.glb``
and its sidecar (``pipeline.export.variants``). ``--validate`` also
runs the Khronos glTF-Validator on every GLB written (needs ``npm ci --prefix
tools/gltf-validator``). Exit codes: 0 exported (and valid); 1 nothing to export, or a file
failed validation, or a transition (or variant) was skipped because it has no ok run or its
export failed (a transition whose runs found no transition, ``no_transition``, ships its
inertialized crossfade and is not an error); 2 not a run directory or bad arguments. Each
exported line says which clip ships ("physics" or "crossfade").
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pipeline.clipend.options import CUTS
from pipeline.defaults import CUT, END


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", help="a run directory written by `run`")
    parser.add_argument("--format", default="glb,bvh", metavar="LIST",
                        help="comma-separated formats to write: glb, bvh (default both)")
    parser.add_argument("--fps", type=float, default=30.0, help="export frame rate (default 30)")
    parser.add_argument("--bvh-scale", type=float, default=100.0, metavar="UNITS",
                        help="BVH units per metre (default 100: centimetres; 1: metres)")
    parser.add_argument("--end", choices=("planted", "inertialize", "linear"), default=None,
                        help=f"how the clip reaches the goal pose (default: the manifest's "
                             f"[export] end, {END} unless it says otherwise)")
    parser.add_argument("--cut", choices=CUTS, default=None,
                        help=f"where the clip is cut: searched near the optimizer's cut for "
                             f"the clip that meets the shipping targets, or at it (default: "
                             f"the manifest's [export] cut, {CUT} unless it says otherwise)")
    parser.add_argument("--skeleton", choices=("rig", "source"), default=None,
                        help="write the clips on the rig or on the states' character file's "
                             "own skeleton (default: the manifest's [export] skeleton)")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="processes exporting transitions side by side (default: one "
                             "per core; the files are the same for any number)")
    parser.add_argument("--validate", action="store_true",
                        help="run the Khronos glTF-Validator on the GLB files written")
    parser.add_argument("--variants", action="store_true",
                        help="also write the best clip of every schedule step to "
                             "clips/<transition>/variants/<vary>=<value>.glb (+ sidecar)")


def run(args: argparse.Namespace) -> int:
    from pipeline.errors import StoreError, ValidationError
    from pipeline.export import export_run
    from pipeline.lock import RunDirLock

    if not (Path(args.run_dir) / "runs.parquet").is_file():
        raise StoreError(f"{args.run_dir}: not a run directory (no runs.parquet)")

    def progress(done: int, total: int, name: str) -> None:
        print(f"[{done}/{total}] {name}", flush=True)

    with RunDirLock(args.run_dir):  # not while a driver writes the directory
        summary = export_run(args.run_dir, formats=args.format.split(","), fps=args.fps,
                             bvh_scale=args.bvh_scale, end=args.end, progress_fn=progress,
                             skeleton=args.skeleton, cut=args.cut, workers=args.workers)
        for name, reason in summary.skipped:
            print(f"skipped {name}: {reason}")
        for item in summary.exported:
            files = ", ".join(sorted(p.name for p in item.files.values()))
            via = f" via {item.via}" if item.via else ""
            print(f"{item.transition}: fitness {item.fitness:.4g} (run {item.run_id}), ships "
                  f"{item.shipped}{via} -> {item.folder} [{files}]")
        if not summary.exported:
            print(f"nothing to export in {args.run_dir}")
            return 1
        variants, variants_skipped = _variants(args, progress) if args.variants else ([], [])
    if args.validate:
        from pipeline.export.validate import check_gltf

        glbs = [p for item in summary.exported for p in item.files.values() if p.suffix == ".glb"]
        glbs += [p for item in variants for p in item.files.values() if p.suffix == ".glb"]
        try:
            check_gltf(glbs)
        except ValidationError as exc:
            print(f"validation failed: {exc}")
            return 1
        print(f"glTF-Validator: {len(glbs)} file(s), 0 errors, 0 warnings")
    # a transition whose runs found no transition is a recorded outcome, not a failed export
    return 1 if summary.failed or variants_skipped else 0


def _variants(args: argparse.Namespace, progress) -> tuple[list, list]:
    """Write and list the variants (``pipeline.export.variants``): (exported, skipped)."""
    from pipeline.export.variants import export_variants

    formats = [f for f in args.format.split(",") if f.strip()]
    result = export_variants(args.run_dir, formats=formats, fps=args.fps,
                             bvh_scale=args.bvh_scale, end=args.end, progress_fn=progress,
                             cut=args.cut)
    for transition, name, reason in result.skipped:
        print(f"skipped variant {transition} {name}: {reason}")
    for item in result.exported:
        print(f"{item.transition} variant {item.name}: fitness {item.fitness:.4g} "
              f"(run {item.run_id}) -> {item.files['variant.json'].parent}")
    if not result.exported and not result.skipped:
        print("no variants: no transition has schedule steps with an ok run")
    return result.exported, result.skipped
