"""Bone-name maps from clip files' skeletons onto the rig's Mecanim bones (DESIGN §4).

Built-in maps list, per rig bone, the source names that stand for it, best first (a rig
``Spine`` is the whole upper torso, so it takes the *chest* bone when the file has one):

- ``mecanim``: Unity Mecanim humanoid names (``Hips``, ``Chest``, ``LeftUpperArm`` ...), which
  is also what this project's own GLB/BVH exports use;
- ``mixamo``: Mixamo rigs, ``mixamorig:Hips`` or ``mixamorigHips`` (any ``namespace:`` prefix
  and the ``mixamorig`` prefix are ignored);
- ``cmu``: CMU mocap BVH as converted by cgspeed / MotionBuilder (``LeftUpLeg``, ``Spine1`` ...).

Names compare case-insensitively after dropping a namespace prefix (``rig:Hips``), a
``mixamorig`` prefix, and ``_``/``-``/``.``/space characters.

A *user* map (the manifest's ``bone_map`` table, or ``bone_map=`` in code) maps **file bone
name -> rig bone name**. Its entries win; the best built-in map fills the rig bones it leaves
out. ``ROBOT_EXPRESSIVE`` below is such a map, for the three.js RobotExpressive character.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from pipeline.errors import BoneMapError, suggest


def _sided(center: dict[str, tuple[str, ...]], sides: dict[str, tuple[str, ...]]
           ) -> dict[str, tuple[str, ...]]:
    """Expand ``{"UpperArm": ("{s}Arm",)}``-style side entries into Left/Right rig bones."""
    out = dict(center)
    for rig_part, names in sides.items():
        for side in ("Left", "Right"):
            out[side + rig_part] = tuple(n.format(s=side) for n in names)
    return out


BUILTIN_MAPS: dict[str, dict[str, tuple[str, ...]]] = {
    "mecanim": _sided(
        {"Hips": ("Hips",), "Spine": ("UpperChest", "Chest", "Spine"), "Head": ("Head",)},
        {"UpperArm": ("{s}UpperArm",), "LowerArm": ("{s}LowerArm",), "Hand": ("{s}Hand",),
         "UpperLeg": ("{s}UpperLeg",), "LowerLeg": ("{s}LowerLeg",), "Foot": ("{s}Foot",)}),
    "mixamo": _sided(
        {"Hips": ("Hips",), "Spine": ("Spine2", "Spine1", "Spine"), "Head": ("Head",)},
        {"UpperArm": ("{s}Arm",), "LowerArm": ("{s}ForeArm",), "Hand": ("{s}Hand",),
         "UpperLeg": ("{s}UpLeg",), "LowerLeg": ("{s}Leg",), "Foot": ("{s}Foot",)}),
    "cmu": _sided(
        {"Hips": ("Hips",), "Spine": ("Spine1", "Spine", "LowerBack"), "Head": ("Head",)},
        {"UpperArm": ("{s}Arm",), "LowerArm": ("{s}ForeArm",), "Hand": ("{s}Hand",),
         "UpperLeg": ("{s}UpLeg",), "LowerLeg": ("{s}Leg",), "Foot": ("{s}Foot",)}),
}

# Example user map: three.js RobotExpressive (file bone -> rig bone). Its "Body" bone carries
# the legs and the pelvis, so it is the rig's Hips; "Torso_1" is the chest; each hand is a fan
# of palm bones, of which the middle one ("Palm2") stands for the hand.
ROBOT_EXPRESSIVE: dict[str, str] = {
    "Body": "Hips", "Torso_1": "Spine", "Head": "Head",
    "UpperArmL": "LeftUpperArm", "LowerArmL": "LeftLowerArm", "Palm2L": "LeftHand",
    "UpperArmR": "RightUpperArm", "LowerArmR": "RightLowerArm", "Palm2R": "RightHand",
    "UpperLegL": "LeftUpperLeg", "LowerLegL": "LeftLowerLeg", "FootL": "LeftFoot",
    "UpperLegR": "RightUpperLeg", "LowerLegR": "RightLowerLeg", "FootR": "RightFoot",
}

# Named example maps, usable as ``clip-info --bone-map robot-expressive``.
EXAMPLE_MAPS: dict[str, dict[str, str]] = {"robot-expressive": ROBOT_EXPRESSIVE}

_PREFIX = re.compile(r"^(?:.*[:|])?(?:mixamorig\d*)?", re.IGNORECASE)
_DROP = re.compile(r"[\s_.\-]")


def normalize_name(name: str) -> str:
    """The comparison key of a bone name: namespace and mixamorig prefixes and separators
    dropped, lower case (``mixamorig:LeftArm`` -> ``leftarm``)."""
    return _DROP.sub("", _PREFIX.sub("", name, count=1)).lower()


@dataclass(frozen=True)
class BoneMapping:
    """Which source joint drives each rig bone.

    rig_to_source: rig bone -> source joint name (mapped rig bones only); kind: the built-in
    map used (``mecanim``/``mixamo``/``cmu``), ``user`` or ``user+<builtin>``.
    """

    rig_to_source: dict[str, str]
    kind: str
    unmapped: tuple[str, ...]  # rig bones no source joint drives (their hinges stay at 0)
    unused: tuple[str, ...]  # source joints that drive no rig bone

    @property
    def coverage(self) -> str:
        n = len(self.rig_to_source)
        return f"{n}/{n + len(self.unmapped)} rig bones"


def builtin_mapping(names: list[str] | tuple[str, ...], map_name: str) -> dict[str, str]:
    """rig bone -> source name under one built-in map (first candidate present wins)."""
    by_key: dict[str, str] = {}
    for n in names:
        by_key.setdefault(normalize_name(n), n)
    out = {}
    for rig_bone, candidates in BUILTIN_MAPS[map_name].items():
        for cand in candidates:
            hit = by_key.get(normalize_name(cand))
            if hit is not None and hit not in out.values():
                out[rig_bone] = hit
                break
    return out


def best_builtin(names: list[str] | tuple[str, ...]) -> tuple[str, dict[str, str]]:
    """The built-in map covering the most rig bones. Ties (the Mixamo and CMU names are
    MotionBuilder's, so they often tie) go to ``mixamo`` when a name has the ``mixamorig``
    prefix, else to ``cmu``; ``mecanim`` first."""
    mixamo = any(re.match(r"^(?:.*[:|])?mixamorig", n, re.IGNORECASE) for n in names)
    order = ["mecanim", "mixamo", "cmu"] if mixamo else ["mecanim", "cmu", "mixamo"]
    scored = [(len(builtin_mapping(names, k)), -i, k) for i, k in enumerate(order)]
    _, _, kind = max(scored)
    return kind, builtin_mapping(names, kind)


def check_user_map(user: dict[str, str], names: list[str] | tuple[str, ...],
                   rig_bones: tuple[str, ...], source: str) -> dict[str, str]:
    """A user map (file bone -> rig bone) checked against the file and the rig; returns it
    inverted (rig bone -> file bone). Raises BoneMapError naming ``bone_map.<bone>``."""
    missing = [b for b in user if b not in names]
    if missing:
        hints = "; ".join(f"{b!r}{suggest(b, list(names))}" for b in missing[:8])
        raise BoneMapError(f"the bone map names bone(s) the file lacks: {hints}; the file's "
                           f"bones: {', '.join(names)}", source=source,
                           field=f"bone_map.{missing[0]}")
    inverted: dict[str, str] = {}
    for file_bone, rig_bone in user.items():
        if rig_bone not in rig_bones:
            raise BoneMapError(f"{rig_bone!r} is not a rig bone{suggest(rig_bone, rig_bones)}; "
                               f"rig bones: {', '.join(rig_bones)}", source=source,
                               field=f"bone_map.{file_bone}")
        if rig_bone in inverted:
            raise BoneMapError(f"rig bone {rig_bone!r} is mapped twice ({inverted[rig_bone]!r} "
                               f"and {file_bone!r})", source=source, field=f"bone_map.{file_bone}")
        inverted[rig_bone] = file_bone
    return inverted


def _side(name: str) -> str:
    """'L', 'R' or '' from a bone name's side marker (Left.., ..L, l_.., .._r, ...)."""
    key = normalize_name(name)
    raw = _PREFIX.sub("", name, count=1)
    if key.startswith("left") or re.search(r"(^[lL][_.]|[_.\-]?L$|[_.\-]l$)", raw):
        return "L"
    if key.startswith("right") or re.search(r"(^[rR][_.]|[_.\-]?R$|[_.\-]r$)", raw):
        return "R"
    return ""


def _example(missing: list[str], names) -> str:
    """A bone_map example for the missing rig bones from look-alike file names."""
    import difflib

    pairs = []
    for bone in missing[:3]:
        pool = [n for n in names if _side(n) == _side(bone)]
        close = difflib.get_close_matches(bone, pool, n=1, cutoff=0.4)
        pairs.append(f'{close[0] if close else "<file bone>"} = "{bone}"')
    return "{ " + ", ".join(pairs) + " }"


def resolve_bone_map(names: list[str] | tuple[str, ...], rig_bones: tuple[str, ...],
                     user: dict[str, str] | None, *, source: str, root: str = "Hips",
                     required: tuple[str, ...] = ()) -> BoneMapping:
    """Map the rig's bones onto a file's joints (``names``): the user map first, the best
    built-in map for the rest. Raises BoneMapError if the rig's root bone or a ``required``
    bone (the legs: a simulated humanoid stands on them) stays unmapped."""
    kind, mapping = best_builtin(names)
    if user:
        chosen = check_user_map(dict(user), names, rig_bones, source)
        used = set(chosen.values())
        extra = {r: s for r, s in mapping.items() if r not in chosen and s not in used}
        mapping = {**chosen, **extra}
        kind = f"user+{kind}" if extra else "user"
    missing = [b for b in (root, *required) if b not in mapping]
    if missing:
        raise BoneMapError(
            f"no bone of the file maps to the rig's {', '.join(missing)} (the built-in Mecanim, "
            f"Mixamo and CMU maps match {len(mapping)} of {len(rig_bones)} rig bones); give a "
            f"bone_map table of file bone = rig bone, e.g. {_example(missing, names)}; the "
            f"file's bones: {', '.join(names)}", source=source, field="bone_map")
    ordered = {b: mapping[b] for b in rig_bones if b in mapping}
    used = set(ordered.values())
    return BoneMapping(ordered, kind, tuple(b for b in rig_bones if b not in ordered),
                       tuple(n for n in names if n not in used))
