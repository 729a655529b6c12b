"""Bone-name maps from clip files' skeletons onto the rig's Mecanim bones (docs/design.md#states).

Built-in maps list, per rig bone, the source names that stand for it, best first (a rig
``Spine`` is the whole upper torso, so it takes the *chest* bone when the file has one):

- ``mecanim``: Unity Mecanim humanoid names (``Hips``, ``Chest``, ``LeftUpperArm`` ...), which
  is also what this project's own GLB/BVH exports use;
- ``mixamo``: Mixamo rigs, ``mixamorig:Hips`` or ``mixamorigHips`` (any ``namespace:`` prefix
  and the ``mixamorig`` prefix are ignored);
- ``cmu``: CMU mocap BVH as converted by cgspeed / MotionBuilder (``LeftUpLeg``, ``Spine1`` ...);
- ``unreal``: Unreal Engine's Mannequin (``pelvis``, ``spine_01``..``spine_05``, ``thigh_l``,
  ``calf_l``, ``foot_l``, ``upperarm_l``, ``lowerarm_l``, ``hand_l``, ``neck_01``, ``head``);
- ``blender``: Blender and Rigify names: a side as ``.L``/``.R``, ``_L``/``_R``, ``_l``/``_r``,
  ``L_``/``R_`` or ``Left``/``Right`` before or after the part (``thigh.L``, ``UpperLeg_L``,
  ``LeftThigh``, ``Thigh_Left``); parts ``thigh``/``upper_leg``/``upleg``, ``shin``/``lower_leg``
  /``calf``/``leg``, ``foot``, ``upper_arm``/``arm``, ``forearm``/``lower_arm``, ``hand``;
  ``pelvis``/``hips`` (Rigify's ``DEF-spine``), the highest of ``chest``/``spine.003``/
  ``spine2``..., ``head`` (Rigify's ``spine.006``). 3ds Max Biped names (``Bip01 L Thigh``)
  read the same way.

Names compare case-insensitively after dropping a namespace prefix (``rig:Hips``), a
``mixamorig`` or ``Bip01`` prefix, Rigify's ``DEF-``/``ORG-`` prefixes, and ``_``/``-``/``.``/
space characters. When no built-in map reaches the hips and the legs, or leaves rig bones out,
``topology_map`` guesses the rest from the hierarchy and rest pose (``docs/clips.md``).

A *user* map (the manifest's ``bone_map`` table, or ``bone_map=`` in code) maps **file bone
name -> rig bone name**. Its entries win; the best built-in map fills the rig bones it leaves
out. ``ROBOT_EXPRESSIVE`` below is such a map, for the three.js RobotExpressive character.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from pipeline.errors import BoneMapError, suggest


def _sided(center: dict[str, tuple[str, ...]], sides: dict[str, tuple[str, ...]],
           tokens: tuple[str, str] = ("Left", "Right")) -> dict[str, tuple[str, ...]]:
    """Expand ``{"UpperArm": ("{s}Arm",)}``-style side entries into Left/Right rig bones;
    ``tokens`` are what ``{s}`` becomes for the left and the right side."""
    out = dict(center)
    for rig_part, names in sides.items():
        for side, token in zip(("Left", "Right"), tokens):
            out[side + rig_part] = tuple(n.format(s=token) for n in names)
    return out


def _any_side(parts: tuple[str, ...]) -> tuple[str, ...]:
    """Every way Blender/Rigify-style names put a side on each part (normalized: separators
    dropped), ``{s}`` being ``l``/``r``: ``thigh{s}`` (thigh.L), ``{s}thigh`` (L_thigh),
    ``thigh{side}``, ``{side}thigh`` with ``{side}`` = ``left``/``right``."""
    return tuple(form.format(p=p, s="{s}", side="{side}") for p in parts
                 for form in ("{p}{s}", "{s}{p}", "{p}{side}", "{side}{p}"))


def _blender_map() -> dict[str, tuple[str, ...]]:
    sides = {"UpperLeg": ("thigh", "upperleg", "upleg"),
             "LowerLeg": ("shin", "lowerleg", "calf", "leg"),
             "Foot": ("foot",), "UpperArm": ("upperarm", "arm"),
             "LowerArm": ("forearm", "lowerarm"), "Hand": ("hand",)}
    out = {"Hips": ("pelvis", "hips", "hip", "spine"),
           "Spine": ("upperchest", "chest", "spine003", "spine002", "spine3", "spine2",
                     "spine1", "spine001", "spine"),
           "Head": ("head", "spine006")}
    for part, names in sides.items():
        for side, s in (("Left", "l"), ("Right", "r")):
            out[side + part] = tuple(n.format(s=s, side=side.lower())
                                     for n in _any_side(names))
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
    "unreal": _sided(
        {"Hips": ("pelvis",), "Spine": ("spine_05", "spine_04", "spine_03", "spine_02",
                                        "spine_01"), "Head": ("head",)},
        {"UpperArm": ("upperarm_{s}",), "LowerArm": ("lowerarm_{s}",), "Hand": ("hand_{s}",),
         "UpperLeg": ("thigh_{s}",), "LowerLeg": ("calf_{s}",), "Foot": ("foot_{s}",)},
        ("l", "r")),
    "blender": _blender_map(),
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

_PREFIX = re.compile(r"^(?:.*[:|])?(?:mixamorig\d*|bip\d+[\s_]|(?:def|org)[-_.])?",
                     re.IGNORECASE)
_DROP = re.compile(r"[\s_.\-]")


def normalize_name(name: str) -> str:
    """The comparison key of a bone name: namespace, mixamorig, Bip01 and DEF-/ORG- prefixes
    and separators dropped, lower case (``mixamorig:LeftArm`` -> ``leftarm``, ``DEF-thigh.L``
    -> ``thighl``)."""
    return _DROP.sub("", _PREFIX.sub("", name, count=1)).lower()


@dataclass(frozen=True)
class BoneMapping:
    """Which source joint drives each rig bone.

    rig_to_source: rig bone -> source joint name (mapped rig bones only); kind: the built-in
    map used (``mecanim``/``mixamo``/``cmu``/``unreal``/``blender``), ``user`` or
    ``user+<builtin>``, with ``+topology`` when the hierarchy placed some bones (``guessed``;
    ``topology`` alone when no name matched); ``notes``: what the topology found and how.
    """

    rig_to_source: dict[str, str]
    kind: str
    unmapped: tuple[str, ...]  # rig bones no source joint drives (their hinges stay at 0)
    unused: tuple[str, ...]  # source joints that drive no rig bone
    guessed: tuple[str, ...] = ()  # rig bones placed by the topology fallback
    notes: tuple[str, ...] = ()

    @property
    def found(self) -> str:
        """How the map was found, in words (``clip-info`` prints it)."""
        parts = []
        if self.kind.startswith("user"):
            parts.append("the user's bone_map")
        names = [k for k in self.kind.split("+") if k not in ("user", "topology")]
        if names:
            parts.append(f"the built-in {names[0]} names")
        if self.guessed:
            parts.append(f"the hierarchy and rest pose for {', '.join(self.guessed)}")
        return " + ".join(parts) or "nothing"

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
    prefix, else to ``cmu``; ``mecanim`` first, ``unreal`` and ``blender`` (whose side and part
    spellings also read most other maps' names) last."""
    mixamo = any(re.match(r"^(?:.*[:|])?mixamorig", n, re.IGNORECASE) for n in names)
    order = ["mecanim", "mixamo", "cmu"] if mixamo else ["mecanim", "cmu", "mixamo"]
    order += ["unreal", "blender"]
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
                     required: tuple[str, ...] = (), skeleton: tuple | None = None
                     ) -> BoneMapping:
    """Map the rig's bones onto a file's joints (``names``): the user map first, the best
    built-in map for the rest, then (given ``skeleton`` = (parents, rest positions (N, 3),
    End Site tips)) the topology fallback for the rig bones still unmapped. Raises
    BoneMapError if the rig's root bone or a ``required`` bone (the legs: a simulated humanoid
    stands on them) stays unmapped."""
    kind, mapping = best_builtin(names)
    chosen: dict[str, str] = {}
    if user:
        chosen = check_user_map(dict(user), names, rig_bones, source)
        used = set(chosen.values())
        extra = {r: s for r, s in mapping.items() if r not in chosen and s not in used}
        mapping = {**chosen, **extra}
        kind = f"user+{kind}" if extra else "user"
    elif not mapping:
        kind = "topology"
    guessed, notes, problems = (), (), ()
    if skeleton is not None and len(mapping) < len(rig_bones):
        mapping, guessed, notes, problems = _fill_from_topology(names, mapping, chosen,
                                                                skeleton, rig_bones)
        kind = kind if not guessed or kind == "topology" else f"{kind}+topology"
    missing = [b for b in (root, *required) if b not in mapping]
    if missing:
        why = f"; the hierarchy: {'; '.join(problems)}" if problems else ""
        raise BoneMapError(
            f"no bone of the file maps to the rig's {', '.join(missing)} (the built-in "
            f"Mecanim, Mixamo, CMU, Unreal and Blender/Rigify names and the hierarchy match "
            f"{len(mapping)} of {len(rig_bones)} rig bones{why}); give a bone_map table of "
            f"file bone = rig bone, e.g. {_example(missing, names)}; the file's bones: "
            f"{', '.join(names)}", source=source, field="bone_map")
    ordered = {b: mapping[b] for b in rig_bones if b in mapping}
    used = set(ordered.values())
    return BoneMapping(ordered, kind, tuple(b for b in rig_bones if b not in ordered),
                       tuple(n for n in names if n not in used), tuple(guessed), tuple(notes))


def _fill_from_topology(names, mapping: dict[str, str], chosen: dict[str, str], skeleton,
                        rig_bones) -> tuple[dict[str, str], list[str], list[str], tuple]:
    """The name map with the topology's guesses for the rig bones it lacks. A name-mapped
    Hips that does not carry both name-mapped upper legs (RobotExpressive's ``Hips`` is its
    pelvis under ``Body``, which carries the legs) is replaced by the guess."""
    from pipeline.clips.topology_map import guess_humanoid

    parents, rest_pos, tips = skeleton
    mapping = dict(mapping)
    hips = mapping.get("Hips")
    legs = [mapping[b] for b in ("LeftUpperLeg", "RightUpperLeg") if b in mapping]
    if hips and "Hips" not in chosen and not all(
            _descends(names, parents, leg, hips) for leg in legs):
        del mapping["Hips"]
    guess = guess_humanoid(list(names), list(parents), rest_pos, tips=tips, known=mapping)
    used = set(mapping.values())
    guessed = []
    for bone in rig_bones:
        joint = guess.rig_to_source.get(bone)
        if bone not in mapping and joint is not None and joint not in used:
            mapping[bone] = joint
            used.add(joint)
            guessed.append(bone)
    return mapping, guessed, guess.notes_for(guessed), guess.problems


def _descends(names, parents, joint: str, ancestor: str) -> bool:
    """Whether ``joint`` lies below ``ancestor`` in the file's hierarchy."""
    j = parents[list(names).index(joint)]
    target = list(names).index(ancestor)
    while j >= 0:
        if j == target:
            return True
        j = parents[j]
    return False
