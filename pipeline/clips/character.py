"""Which character file a set of states comes from (``[export] skeleton = "source"``).

Clips can be written back on a character's own skeleton only when every state's clip comes
from one skeleton: animations of one glTF/GLB file, or BVH files with one hierarchy (same
joint names, parents and OFFSETs). ``character_file`` names that file (the first state's) or
raises one error naming the state, its file and the valid choices.
"""

from __future__ import annotations

from pathlib import Path

from pipeline.errors import ManifestError

SKELETONS = ("rig", "source")
DEFAULT_SKELETON = "rig"


def split_ref(ref: str) -> tuple[str, str | None]:
    """``file.glb#Anim`` -> (file, "Anim"); ``walk.bvh`` -> (walk.bvh, None)."""
    path, _, anim = str(ref).partition("#")
    return path, anim or None


def _is_file_clip(ref: str) -> bool:
    return Path(split_ref(ref)[0]).suffix.lower() in (".bvh", ".glb", ".gltf")


def skeleton_key(path: str) -> tuple:
    """What makes two files' skeletons the same: the file itself for glTF (its meshes and
    skins come along); for BVH the joint names, parents and OFFSETs."""
    from pipeline.clips.bvh import read_bvh
    from pipeline.clips.gltf import clip_file_kind

    if clip_file_kind(path) == "gltf":
        return ("gltf", str(Path(path).resolve()))
    bvh = read_bvh(path)
    return ("bvh",) + tuple((j.name, j.parent, tuple(round(v, 6) for v in j.offset))
                            for j in bvh.joints)


def character_file(states: list[tuple[str, str]], *, source: str | None = None) -> str:
    """The character file of ``states`` ((name, clip reference) pairs): the first state's
    file, when all share its skeleton. Raises ManifestError (field ``export.skeleton``)."""
    choices = ('valid choices: skeleton = "rig" (every clip on the project\'s humanoid), or '
               'skeleton = "source" with every state\'s clip from one character file')
    first, key = None, None
    for name, ref in states:
        if not _is_file_clip(ref):
            raise ManifestError(
                f'skeleton = "source": state {name!r} takes the built-in or authored clip '
                f"{ref!r}, which is on the rig, not on a character file; {choices}",
                source=source, field="export.skeleton")
        path = split_ref(ref)[0]
        this = skeleton_key(path)
        if first is None:
            first, key = (name, path), this
        elif this != key:
            raise ManifestError(
                f'skeleton = "source": state {name!r} comes from {path}, whose skeleton is not '
                f"the one of state {first[0]!r} ({first[1]}); {choices}",
                source=source, field="export.skeleton")
    if first is None:
        raise ManifestError(f'skeleton = "source" with no state; {choices}', source=source,
                            field="export.skeleton")
    return first[1]
