"""Clips: the ``Clip`` type, built-in authored clips, file import, and states taken from clips.

``load_clip(ref)`` resolves a clip reference as manifests write it:

- a built-in name (``stand``, ``crouch``, ``walk``: ``manifests/clips/<name>.toml``);
- an authored TOML clip file (``*.toml``);
- a BVH file (``*.bvh``) or a glTF/GLB animation (``*.glb#Walking``), retargeted onto the rig.
"""

from __future__ import annotations

from pathlib import Path

from pipeline.clips.clip import Clip, check_file_size
from pipeline.clips.state import Kinematics, State, heading_of, state_at
from pipeline.errors import ClipError
from pipeline.paths import builtin_clips_dir
from pipeline.shipped import clip_key, lookup

__all__ = ["Clip", "Kinematics", "State", "builtin_clip_names", "heading_of", "load_clip", "state_clip",
           "state_at"]

_CACHE: dict[tuple, Clip] = {}


def builtin_clip_names() -> list[str]:
    return sorted(p.stem for p in builtin_clips_dir().glob("*.toml"))


def state_clip(state, rig: str) -> Clip:
    """The clip of a state (anything with ``clip`` and ``bone_map``: a ``ClipState``, a
    manifest state) on ``rig``, through ``load_clip``'s cache."""
    return load_clip(state.clip, rig=rig, bone_map=dict(state.bone_map) or None)


def load_clip(ref: str, *, rig: str = "humanoid30", base_dir: str | Path | None = None,
              bone_map: dict[str, str] | None = None, limits: bool = True) -> Clip:
    """Load (cached per process and file modification time) the clip ``ref`` names; a clip
    the driver shipped with the run (``pipeline.shipped``) is taken from there. ``limits``:
    a file's hinge angles clamped to the rig's limits (the physics' clip); False keeps the
    file's angles beyond them (a kinematic import; built-in clips are within the limits)."""
    shipped = lookup(*clip_key(ref, rig, bone_map)) if limits else None
    if shipped is not None and base_dir is None:
        return shipped
    path_part, _, anim = str(ref).partition("#")
    suffix = Path(path_part).suffix.lower()
    if not suffix:
        path = builtin_clips_dir() / f"{path_part}.toml"
        if not path.is_file():
            names = ", ".join(builtin_clip_names())
            raise ClipError(f"unknown built-in clip {ref!r}; built-in clips: {names} "
                            "(or give a .toml, .bvh, .glb or .gltf file path)", field="clip")
    else:
        path = Path(path_part)
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
    if not path.is_file():
        raise ClipError("clip file not found", source=str(path), field="clip")
    check_file_size(path)
    key = (str(path.resolve()), anim, rig, tuple(sorted((bone_map or {}).items())),
           path.stat().st_mtime_ns, limits)
    if key not in _CACHE:
        _CACHE[key] = _load_uncached(path, suffix or ".toml", anim, rig, bone_map, limits)
    return _CACHE[key]


def _load_uncached(path: Path, suffix: str, anim: str, rig: str, bone_map, limits: bool
                   ) -> Clip:
    if suffix == ".toml":
        from pipeline.clips.authored import load_authored_clip

        clip = load_authored_clip(path)
        if clip.rig != rig:
            raise ClipError(f"clip is for rig {clip.rig!r}, not {rig!r}", source=str(path),
                            field="rig")
        return clip
    if suffix == ".bvh":
        from pipeline.clips.bvh import load_bvh_clip

        return load_bvh_clip(path, rig=rig, bone_map=bone_map, limits=limits)
    if suffix in (".glb", ".gltf"):
        from pipeline.clips.gltf import load_gltf_clip

        return load_gltf_clip(path, animation=anim or None, rig=rig, bone_map=bone_map,
                              limits=limits)
    raise ClipError(f"unknown clip file type {suffix!r}; expected .toml, .bvh, .glb or .gltf",
                    source=str(path), field="clip")
