"""``python -m pipeline clip-info FILE[#animation]``: describe a BVH or glTF/GLB clip file.

Prints the file's skeleton (joint tree), frame rate, frame count and duration, its animations
(glTF), and how it maps onto the rig: the map and how it was found (a user map, built-in
names, the hierarchy's guesses and why), mapping coverage (mapped / unmapped rig bones, unused
file joints), the leg-length scale, ground shift, and the clamping summary (which joints were
clamped to the rig's limits, by how much, in how many frames). The file type is told by its
content, not its name. ``--preview OUT.glb`` also writes the imported animation on the rig
and on the file's own skeleton (``pipeline/export/mapping_preview.py``). ``--bone-map`` takes a TOML file (``file bone = "rig bone"`` lines,
top level or under ``[bone_map]``) or the name of an example map (``robot-expressive``);
``--map FILE_BONE=RIG_BONE`` adds single entries.

Exit codes: 0 described and mapped; 1 read but not mappable (the reason is printed);
2 unreadable file or bad arguments.
"""

from __future__ import annotations

import argparse
import json
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="a .bvh, .glb or .gltf file, optionally #AnimationName")
    parser.add_argument("--rig", default="humanoid30", help="rig to map onto (default humanoid30)")
    parser.add_argument("--bone-map", metavar="TOML|NAME", default=None,
                        help="bone map: a TOML file of file bone = rig bone, or an example "
                             "map name (robot-expressive)")
    parser.add_argument("--map", action="append", default=[], metavar="FILE_BONE=RIG_BONE",
                        help="one bone-map entry (repeatable)")
    parser.add_argument("--scale", type=float, default=None, metavar="M",
                        help="BVH: metres per file unit (default: guessed from the hip height)")
    parser.add_argument("--no-tree", action="store_true", help="do not print the joint tree")
    parser.add_argument("--preview", metavar="OUT.glb", default=None,
                        help="write the imported animation on the rig (OUT.glb) and on the "
                             "file's own skeleton (OUT.source.glb or .bvh) to check the "
                             "mapping in a viewer")
    parser.add_argument("--json", action="store_true", help="print the description as JSON")


def read_bone_map(spec: str | None, entries: list[str]) -> dict[str, str] | None:
    """The bone map given by ``--bone-map`` and ``--map`` (None when neither is given)."""
    import tomllib
    from pathlib import Path

    from pipeline.clips.bonemaps import EXAMPLE_MAPS
    from pipeline.errors import ConfigError, suggest

    out: dict[str, str] = {}
    if spec in EXAMPLE_MAPS:
        out.update(EXAMPLE_MAPS[spec])
    elif spec:
        path = Path(spec)
        if not path.is_file():
            names = list(EXAMPLE_MAPS)
            raise ConfigError(f"no such file or example map {spec!r}{suggest(spec, names)}; "
                              f"example maps: {', '.join(names)}", field="--bone-map")
        try:
            doc = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"not valid TOML: {exc}", source=str(path)) from None
        table = doc.get("bone_map", doc)
        out.update({str(k): str(v) for k, v in table.items() if isinstance(v, str)})
    for entry in entries:
        file_bone, sep, rig_bone = entry.partition("=")
        if not sep or not file_bone or not rig_bone:
            raise ConfigError(f"expected FILE_BONE=RIG_BONE, got {entry!r}", field="--map")
        out[file_bone.strip()] = rig_bone.strip()
    return out or None


def describe(path: str, animation: str | None, args: argparse.Namespace) -> dict:
    """Skeleton, timing and (if mappable) retarget report of one clip file."""
    from pipeline.clips.bvh import bvh_motion, read_bvh
    from pipeline.clips.gltf import clip_file_kind, gltf_motion, read_gltf
    from pipeline.clips.retarget import retarget
    from pipeline.errors import ClipError

    kind = clip_file_kind(path)
    if kind == "bvh":
        if animation:
            raise ClipError("a BVH file holds one motion; drop the '#' part", source=path,
                            field=f"#{animation}")
        motion = bvh_motion(read_bvh(path), scale=args.scale)
    else:
        motion = gltf_motion(read_gltf(path), animation)
    info = {"file": path, "format": kind, "joints": list(motion.names),
            "parents": list(motion.parents), "fps": motion.fps, "frames": motion.n_frames,
            "duration": (motion.n_frames - 1) / motion.fps, **motion.info}
    try:
        clip = retarget(motion, rig=args.rig, bone_map=read_bone_map(args.bone_map, args.map))
    except ClipError as exc:  # BoneMapError included: describe what we can
        info["mapping_error"] = str(exc)
        return info
    info["retarget"] = clip.notes["retarget"]
    info["clip"] = {"fps": clip.fps, "frames": clip.n_frames, "duration": clip.duration}
    if getattr(args, "preview", None):
        from pipeline.export.mapping_preview import write_mapping_preview

        written = write_mapping_preview(path, animation, clip, args.preview,
                                        bone_map=read_bone_map(args.bone_map, args.map))
        info["preview"] = [str(p) for p in written]
    return info


def _tree(names: list[str], parents: list[int]) -> list[str]:
    depth = []
    for p in parents:
        depth.append(0 if p < 0 else depth[p] + 1)
    return ["    " + "  " * d + n for n, d in zip(names, depth)]


def _print(info: dict, tree: bool) -> None:
    print(f"file        {info['file']} ({info['format'].upper()})")
    root = info["joints"][info["parents"].index(-1)] if -1 in info["parents"] else "?"
    extra = f", {info['end_sites']} end sites" if "end_sites" in info else ""
    print(f"skeleton    {len(info['joints'])} joints{extra}; root {root}")
    if tree:
        print("\n".join(_tree(info["joints"], info["parents"])))
    print(f"timing      {info['fps']:g} Hz, {info['frames']} frames, {info['duration']:.3f} s")
    if "animations" in info:
        shown = [f"[{a}]" if a == info["animation"] else a for a in info["animations"]]
        print(f"animations  {len(shown)}: {', '.join(shown)}")
    if "mapping_error" in info:
        print(f"mapping     none: {info['mapping_error']}")
        return
    r = info["retarget"]
    print(f"mapping     {r['coverage']} ({r['map']} map), found from {r.get('found', r['map'])}")
    for note in r.get("guess_notes", []):
        print(f"    guessed: {note}")
    for rig_bone, src in r["mapped"].items():
        print(f"    {rig_bone:<14} <- {src}")
    print(f"unmapped    {', '.join(r['unmapped']) or '-'}")
    print(f"unused      {', '.join(r['unused']) or '-'}")
    print(f"units       {r['unit_m']:.4g} m/unit ({r['unit']}); leg scale {r['scale']:.4g}; "
          f"ground shift {r['ground_shift_m']:+.3f} m" + _lift_text(r.get("ground_lift") or {})
          + ("; first frame dropped (a lead-in pose)" if r.get("dropped_first_frame") else ""))
    if info.get("preview"):
        print(f"preview     {info['preview'][0]} (on the rig), {info['preview'][1]} (on the "
              "file's skeleton: mapped joints as the rig carries them)")
    clamps = r["clamped"]
    if not clamps:
        print("clamping    none (every joint within the rig's limits)")
        return
    print(f"clamping    {len(clamps)} joint(s), up to {r['max_clamp_deg']:.2f} deg:")
    for joint, c in sorted(clamps.items(), key=lambda kv: -kv[1]["max_deg"]):
        print(f"    {joint:<24} up to {c['max_deg']:7.2f} deg in {c['frames']} frame(s)")


def run(args: argparse.Namespace) -> int:
    path, _, animation = args.file.partition("#")
    info = describe(path, animation or None, args)
    if args.json:
        json.dump(info, sys.stdout, indent=2, default=str)
        print()
    else:
        _print(info, tree=not args.no_tree)
    return 1 if "mapping_error" in info else 0


def _lift_text(lift: dict) -> str:
    """The sinking frames the import lifted, for the ``units`` line."""
    frames = lift.get("frames") or []
    if not frames:
        return ""
    deepest = max(d for _, d in frames)
    return f"; {len(frames)} sinking frame(s) lifted, up to {deepest * 1000:.1f} mm"
