"""``python -m pipeline bench character``: a character's own graph, exported on its skeleton.

Runs ``manifests/robot-graph.toml`` (RobotExpressive's idle, walk, run and sit with its seat,
every transition; ``[export] skeleton = "source"``) at its budget into a run directory that is
kept and resumes (``--out``, default ``runs/bench-character-<manifest name>``; ``--scale``
and its parts as for ``run``), with the
retries the export asks for, then:

1. exports it on the rig and reads each transition back (the rig clip it is made from), then
   on the character (the manifest's skeleton);
2. per transition (``pipeline.export.source_check``): the largest per-joint angle jump at each
   seam of its preview on the character, against the crossfade's (the animations' own
   one-frame turn there), and the round trip (the character's file read back without the rig's
   limits on every mapped joint, and with them where the file stays within them);
3. the Khronos glTF-Validator on ``library.glb`` and every transition and preview GLB, and
   three.js's GLTFLoader on ``library.glb``: the character's skinned meshes, every track bound
   to a node, every clip valid (each needs Node.js and ``npm ci`` in its ``tools/`` folder;
   missing, the check says so and counts as not passed).

The last line is one JSON object: ``transitions``, ``seams_within_crossfade`` (of the seams
measured), ``worst_seam_over_crossfade_rad``, ``round_trip_free_rad``, ``round_trip_kept_rad``,
``validator`` {files, errors, warnings}, ``three`` {skinned_meshes, animations,
unbound_tracks, invalid}, ``verdicts`` (``pipeline.bench.verdicts``) and ``wall_s``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from pipeline.bench.progress import progress_printer
from pipeline.commands.scale_args import add_scale_arguments, scale_options, scale_suffix
from pipeline.paths import manifests_dir


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--manifest", default=str(manifests_dir() / "robot-graph.toml"),
                        help="a graph with [export] skeleton = \"source\" (default: "
                             "manifests/robot-graph.toml)")
    add_scale_arguments(parser)
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="CPUs of the embedded Ray (default: all cores)")
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="run on an existing Ray cluster instead")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="the run directory (default runs/bench-character-<name>; resumes)")


def _run(manifest, out: Path, args: argparse.Namespace) -> bool:
    from pipeline.export.choice import retry_gate
    from pipeline.runner import run_manifest

    summary = run_manifest(manifest, out, address=args.address, workers=args.workers,
                           progress_fn=progress_printer(), notify=print,
                           retry_gate=retry_gate(out, workers=args.workers))
    if summary.interrupted:
        print(f"interrupted: run the same command again to resume {out}")
        return False
    print(f"runs: {summary.runs_done} done, {summary.runs_skipped} already done, "
          f"{summary.runs_failed} failed; {summary.evaluations:,} evaluations")
    return True


def _exported_on_rig(out: Path) -> dict:
    """Export on the rig; each exported transition's GLB read back (the rig clip)."""
    from pipeline.clips.gltf import load_gltf_clip
    from pipeline.export import export_run

    summary = export_run(out, skeleton="rig", formats=("glb",))
    return {e.transition: load_gltf_clip(e.folder / "transition.glb") for e in summary.exported}


def _per_transition(out: Path, names: list[str], on_rig: dict) -> dict:
    from pipeline.export.source_check import round_trip, seam_jumps

    seams = within = 0
    worst = free = kept = 0.0
    print(f"{'transition':<14} {'seam in':>9} {'fade in':>9} {'seam out':>9} {'fade out':>9} "
          f"{'trip free':>10} {'trip kept':>10}  clamped")
    for name in names:
        j, r = seam_jumps(out, name), round_trip(out, name, on_rig[name])
        for a, b in ((j.seam_in, j.crossfade_in), (j.seam_out, j.crossfade_out)):
            if a is not None:
                seams, within = seams + 1, within + (a <= b + 1e-5)
                worst = max(worst, a - b)
        free, kept = max(free, r.free), max(kept, r.kept)
        cell = [f"{v:9.4f}" if v is not None else f"{'-':>9}"
                for v in (j.seam_in, j.crossfade_in, j.seam_out, j.crossfade_out)]
        print(f"{name:<14} {' '.join(cell)} {r.free:10.2e} {r.kept:10.2e}  "
              f"{', '.join(r.clamped) or '-'}")
    print(f"seams (rad, largest per-joint turn between two frames) within the crossfade's: "
          f"{within} of {seams}; round trip (rad): {free:.2e} without the limits, {kept:.2e} "
          "with them where the file stays within them")
    return {"seams": seams, "seams_within_crossfade": within,
            "worst_seam_over_crossfade_rad": worst, "round_trip_free_rad": free,
            "round_trip_kept_rad": kept}


def _files(out: Path, names: list[str]) -> dict:
    from pipeline.errors import PipelineError
    from pipeline.export.threecheck import load_with_three
    from pipeline.export.validate import summarize, validate_gltf

    clips = out / "clips"
    files = [clips / "library.glb"] + [clips / n / f for n in names
                                       for f in ("transition.glb", "preview.glb")
                                       if (clips / n / f).is_file()]
    result: dict = {}
    try:
        reports = validate_gltf(files)
        errors = sum(r["issues"]["numErrors"] for r in reports)
        warnings = sum(r["issues"]["numWarnings"] for r in reports)
        result["validator"] = {"files": len(reports), "errors": errors, "warnings": warnings}
        for r in reports:
            if r["issues"]["numErrors"] or r["issues"]["numWarnings"]:
                print("  " + summarize(r))
        print(f"glTF-Validator: {len(reports)} files, {errors} errors, {warnings} warnings")
    except PipelineError as exc:
        print(f"glTF-Validator: not run ({exc})")
        result["validator"] = None
    try:
        lib = load_with_three([clips / "library.glb"])[0]
        anims = lib["animations"]
        result["three"] = {"skinned_meshes": lib["skinned_meshes"], "animations": len(anims),
                           "unbound_tracks": sum(a["unbound"] for a in anims),
                           "invalid": sum(not a["valid"] for a in anims)}
        print("three.js library.glb: {skinned_meshes} skinned meshes, {animations} animations, "
              "{unbound_tracks} unbound tracks, {invalid} invalid clips".format(**result["three"]))
    except PipelineError as exc:
        print(f"three.js: not run ({exc})")
        result["three"] = None
    return result


def run(args: argparse.Namespace) -> int:
    from pipeline.bench.verdicts import describe, graph_tally
    from pipeline.export import export_run
    from pipeline.manifest import load_manifest

    t0 = time.perf_counter()
    manifest = load_manifest(args.manifest, **scale_options(args))
    if manifest.export_skeleton != "source":
        print(f"error: {args.manifest}: this benchmark exports on the character's skeleton; "
              "the manifest needs [export] skeleton = \"source\"")
        return 2
    out = Path(args.out or f"runs/bench-character-{manifest.name}{scale_suffix(manifest)}")
    print(f"{manifest.name}: {len(manifest.transitions)} transitions -> {out} (resumable)",
          flush=True)
    if not _run(manifest, out, args):
        return 130
    on_rig = _exported_on_rig(out)
    summary = export_run(out)
    names = [e.transition for e in summary.exported]
    print(f"export on the character: {len(names)} transitions"
          + (f", {len(summary.skipped)} skipped" if summary.skipped else ""))
    result = {"transitions": len(names), **_per_transition(out, names, on_rig),
              **_files(out, names)}
    result["verdicts"] = graph_tally(out)
    for line in describe(result["verdicts"]):
        print(line)
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(result))
    return 0
