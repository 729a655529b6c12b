"""Retargeting a file's skeleton animation onto the rig (docs/clips.md).

Importers (``bvh.py``, ``gltf.py``) hand over a ``SourceMotion``: every joint's *world*
position and rotation per frame and at rest, in the file's own frame and units. ``retarget``:

1. maps rig bones to file joints (``bonemaps.resolve_bone_map``);
2. finds the rotation A from the file's frame into the rig's (Z up, +X forward, +Y left) from
   the rest pose's up (hips -> head) and left (right hip -> left hip), snapped to axes;
3. aligns rest poses: C_b turns the rig's rest bone direction into the file's (T-pose, A-pose);
4. gives rig bone b the world rotation ``T_b(f) = A G_s(f) G_s(rest)^-1 A^-1 C_b``;
5. solves, root to leaves, the local rotation ``W_parent^-1 T_b`` (achieved parent) for the
   bone's hinge angles: Davenport angles about the hinge axes for a ball joint (scipy's
   ``as_davenport``, intrinsic; the second solution when it fits the limits better), the twist
   about the axis for a 1-hinge joint; then clamps to the limits and reports the amounts;
6. places the root: hip centre scaled by the leg-length ratio, then the clip grounded (one
   constant, and the frames that still sink lifted out of the floor: ``grounding.py``) unless the file's skeleton is the rig's own (our exports read back exactly).

Quaternions here are scipy's (x, y, z, w); the Clip's root quaternion is MuJoCo's (w, x, y, z).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.clips.bonemaps import BoneMapping, resolve_bone_map
from pipeline.clips.clip import Clip
from pipeline.errors import ClipError, RigError
from pipeline.rig import Rig, load_rig

SNAP_DEG = 15.0  # snap the file's up/left axes to a coordinate axis within this angle
HIP_HEIGHT_M = 0.85  # typical hip-joint-to-ankle height of an adult, for the unit guess
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "ft": 0.3048}
SAME_SKELETON_M = 1e-4  # rest joints within this of the rig's (after scaling): our own export


@dataclass(frozen=True, eq=False)
class SourceMotion:
    """A file's skeleton animation as world transforms (file frame and units, any up axis).

    names (N,) joint names; parents (N,) parent index or -1; rest_pos (N, 3) and rest_rot
    (N, 4, scipy x y z w) the rest/bind pose; pos (F, N, 3) and rot (F, N, 4) per frame at
    ``fps`` Hz. unit: metres per file unit, or None to guess from the hip height. tips:
    (joint index, (3,) rest position) of BVH End Sites (the topology fallback reads them).
    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    rest_pos: np.ndarray
    rest_rot: np.ndarray
    pos: np.ndarray
    rot: np.ndarray
    fps: float
    source: str
    fmt: str
    unit: float | None = None
    info: dict = field(default_factory=dict)
    tips: tuple = ()

    @property
    def n_frames(self) -> int:
        return self.pos.shape[0]


@dataclass(frozen=True, eq=False)
class RigSkeleton:
    """The rig's bones at rest (Z up, +X forward, metres) with each bone's hinges.

    parent (B,) bone index or -1; rest_pos (B, 3) world rest positions; child (B,) the bone
    that gives a bone its direction (-1 for leaves); axes / ranges / qidx: per bone, the hinge
    axes (n, 3, body frame), limits (n, 2, rad) and qpos indices.
    """

    rig: Rig
    names: tuple[str, ...]
    parent: np.ndarray
    rest_pos: np.ndarray
    child: np.ndarray
    axes: tuple[np.ndarray, ...]
    ranges: tuple[np.ndarray, ...]
    qidx: tuple[np.ndarray, ...]

    def bone_index(self, name: str) -> int:
        return self.names.index(name)


@functools.lru_cache(maxsize=4)
def rig_skeleton(rig_name: str) -> RigSkeleton:
    """The rig's skeleton (cached). Rigs with rotated rest bodies or off-origin hinges are
    refused: the exporters and this retargeter assume neither."""
    rig = load_rig(rig_name)
    model = rig.base_model()
    names = rig.bone_names
    parent = np.array([names.index(b.parent) if b.parent else -1 for b in rig.bones])
    rest = np.array(rig.bone_offset, dtype=float)
    for b in range(1, len(names)):
        rest[b] = rest[parent[b]] + rig.bone_offset[b]
    axes, ranges, qidx = [], [], []
    for bone in rig.bones:
        body = model.body(bone.body)
        if not np.allclose(body.quat, [1, 0, 0, 0]):
            raise RigError(f"bone {bone.name!r} has a rest rotation; not supported", field="rig")
        jids = [model.joint(j).id for j in bone.joints]
        if jids and not np.allclose(model.jnt_pos[jids], 0.0):
            raise RigError(f"bone {bone.name!r} has hinges off its origin", field="rig")
        axes.append(model.jnt_axis[jids].reshape(-1, 3).copy())
        ranges.append(rig.joint_range[[rig.joint_names.index(j) for j in bone.joints]]
                      .reshape(-1, 2))
        qidx.append(np.array([7 + rig.joint_names.index(j) for j in bone.joints], dtype=int))
    return RigSkeleton(rig, names, parent, rest, _primary_children(names, parent, rig),
                       tuple(axes), tuple(ranges), tuple(qidx))


def _primary_children(names, parent, rig: Rig) -> np.ndarray:
    """Per bone, the child on the same side (Left/Right/centre) with the longest offset."""
    side = [n[:4] if n.startswith("Left") else n[:5] if n.startswith("Right") else ""
            for n in names]
    out = np.full(len(names), -1)
    for b in range(len(names)):
        kids = [c for c in range(len(names)) if parent[c] == b and side[c] == side[b]]
        if kids:
            out[b] = max(kids, key=lambda c: float(np.linalg.norm(rig.bone_offset[c])))
    return out


# ---------------------------------------------------------------------------- rotations

def hinge_rotation(axes: np.ndarray, angles: np.ndarray) -> Rotation:
    """(F,) rotations of hinges ``axes`` (n, 3) at ``angles`` (F, n) applied in order
    (intrinsic: R = R_1 R_2 ... R_n), as MuJoCo composes a body's joints."""
    out = Rotation.identity(len(angles))
    for k in range(len(axes)):
        out = out * Rotation.from_rotvec(angles[:, k:k + 1] * axes[k])
    return out


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _violation(a: np.ndarray, ranges: np.ndarray) -> np.ndarray:
    return (np.maximum(ranges[:, 0] - a, 0) + np.maximum(a - ranges[:, 1], 0)).sum(axis=1)


def solve_hinges(local: Rotation, axes: np.ndarray, ranges: np.ndarray) -> np.ndarray:
    """Hinge angles (F, n) reproducing the local rotations ``local`` (F,) as well as the
    hinges allow (exactly for n = 3 orthogonal-consecutive axes), before clamping."""
    n = len(axes)
    if n == 1:
        q = local.as_quat()
        return _wrap(2 * np.arctan2(q[:, :3] @ axes[0], q[:, 3]))[:, None]
    if n == 2:  # solve with a virtual third hinge, then drop it
        third = np.cross(axes[0], axes[1])
        full = np.vstack([axes, third / np.linalg.norm(third)])
        return solve_hinges(local, full, np.vstack([ranges, [[-np.pi, np.pi]]]))[:, :2]
    if n != 3:
        raise RigError(f"a bone with {n} hinges is not supported", field="rig")
    primary = local.as_davenport(axes, "intrinsic", suppress_warnings=True)
    alt = _wrap(np.stack([primary[:, 0] + np.pi, np.pi - primary[:, 1],
                          primary[:, 2] + np.pi], axis=1))
    better = _violation(alt, ranges) < _violation(primary, ranges) - 1e-12
    return np.where(better[:, None], alt, primary)


def rotation_between(a: np.ndarray, b: np.ndarray) -> Rotation:
    """The shortest rotation turning direction ``a`` into direction ``b`` (3,)."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-12:
        if c > 0:
            return Rotation.identity()
        perp = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
        return Rotation.from_rotvec(np.pi * perp / np.linalg.norm(perp))
    return Rotation.from_rotvec(axis / s * np.arctan2(s, c))


def local_rotations(sk: RigSkeleton, qpos: np.ndarray) -> list[Rotation]:
    """Per bone, the (F,) rotations relative to the parent (the root's: world), rig frame."""
    qpos = np.atleast_2d(qpos)
    out = [Rotation.from_quat(qpos[:, 3:7], scalar_first=True)]
    for b in range(1, len(sk.names)):
        out.append(hinge_rotation(sk.axes[b], qpos[:, sk.qidx[b]]))
    return out


# ---------------------------------------------------------------------------- frames

def _snap(v: np.ndarray) -> np.ndarray:
    v = v / np.linalg.norm(v)
    k = int(np.argmax(np.abs(v)))
    if abs(v[k]) >= np.cos(np.radians(SNAP_DEG)):
        out = np.zeros(3)
        out[k] = np.sign(v[k])
        return out
    return v


def source_axes(m: SourceMotion, idx: dict[str, int]) -> Rotation:
    """Rotation from the file's frame into the rig's, from the rest pose's up and left."""
    hips, top = idx["Hips"], next((idx[b] for b in ("Head", "Spine") if b in idx), None)
    up = m.rest_pos[top] - m.rest_pos[hips] if top is not None else np.array([0, 1.0, 0])
    up = up if np.linalg.norm(up) > 1e-9 else np.array([0, 1.0, 0])
    pairs = [("LeftUpperLeg", "RightUpperLeg"), ("LeftUpperArm", "RightUpperArm")]
    left = next((m.rest_pos[idx[a]] - m.rest_pos[idx[b]] for a, b in pairs
                 if a in idx and b in idx), np.array([1.0, 0, 0]))
    u = _snap(up)
    left = left - np.dot(left, u) * u
    if np.linalg.norm(left) < 1e-9:
        raise ClipError("cannot tell the skeleton's left from its rest pose (left and right "
                        "joints coincide or line up vertically)", source=m.source, field="rest")
    lv = _snap(left) - np.dot(_snap(left), u) * u
    lv /= np.linalg.norm(lv)
    return Rotation.from_matrix(np.stack([np.cross(lv, u), lv, u]))


def rest_alignment(m: SourceMotion, idx: dict[str, int], sk: RigSkeleton, axes: Rotation
                   ) -> list[Rotation]:
    """Per rig bone, C_b (rig frame) turning the rig's rest bone into the file's rest bone."""
    out = [Rotation.identity()]
    for b in range(1, len(sk.names)):
        c, name = sk.child[b], sk.names[b]
        align = out[sk.parent[b]] if c >= 0 or not _upright_leaf(sk, b) else Rotation.identity()
        if c >= 0 and name in idx and sk.names[c] in idx:
            d_s = axes.apply(m.rest_pos[idx[sk.names[c]]] - m.rest_pos[idx[name]])
            if np.linalg.norm(d_s) > 1e-9 * (1 + np.abs(m.rest_pos).max()):
                align = rotation_between(sk.rest_pos[c] - sk.rest_pos[b], d_s)
        out.append(align)
    return out


def _upright_leaf(sk: RigSkeleton, b: int) -> bool:
    """A leaf hanging off a vertical bone (a foot off the shin, the head off the spine): in a
    rest pose it is level/upright whatever its parent does, so its C_b is the identity. Other
    leaves (hands) continue their parent bone and take the parent's C_b."""
    d = sk.rest_pos[b] - sk.rest_pos[sk.parent[b]]
    return bool(abs(d[2]) >= np.cos(np.radians(45.0)) * np.linalg.norm(d))


def drop_lead_in(m: SourceMotion) -> tuple[SourceMotion, bool]:
    """Drop a first frame that jumps to the rest of the clip (a converter's T-pose frame, as
    in cgspeed's CMU BVH files): some joint turns by more than 20 degrees and by more than 5x
    the largest (99th percentile) turn between any two later frames."""
    if m.n_frames < 4:
        return m, False
    step = np.stack([(Rotation.from_quat(m.rot[f + 1]) * Rotation.from_quat(m.rot[f]).inv())
                     .magnitude().max() for f in range(min(m.n_frames - 1, 64))])
    if step[0] <= max(np.radians(20.0), 5.0 * np.percentile(step[1:], 99)):
        return m, False
    return replace(m, pos=m.pos[1:], rot=m.rot[1:]), True


def _leg_length(pos: np.ndarray, idx: dict[str, int]) -> float | None:
    """Mean hip-knee-ankle length over the sides whose three leg bones are in ``idx``."""
    lengths = []
    for side in ("Left", "Right"):
        chain = [f"{side}UpperLeg", f"{side}LowerLeg", f"{side}Foot"]
        if all(b in idx for b in chain):
            p = pos[[idx[b] for b in chain]]
            lengths.append(np.linalg.norm(p[1] - p[0]) + np.linalg.norm(p[2] - p[1]))
    return float(np.mean(lengths)) if lengths and np.mean(lengths) > 0 else None


def guess_unit(hip_height: float) -> tuple[float, str]:
    """Metres per file unit from the rest hip height in file units: the standard unit (m, cm,
    mm, inch, ft) giving an adult's hip height within a factor 1.6, else a plain ratio."""
    name, unit = min(UNITS.items(), key=lambda kv: abs(np.log(hip_height * kv[1] / HIP_HEIGHT_M)))
    if abs(np.log(hip_height * unit / HIP_HEIGHT_M)) <= np.log(1.6):
        return unit, f"guessed {name} from a hip height of {hip_height:.4g} units"
    ratio = HIP_HEIGHT_M / hip_height
    return ratio, (f"guessed {ratio:.4g} m/unit from a hip height of {hip_height:.4g} units "
                   f"(no standard unit fits)")


# ---------------------------------------------------------------------------- retarget

def retarget(m: SourceMotion, *, rig: str = "humanoid30", bone_map: dict[str, str] | None = None,
             name: str = "", ground: bool = True, limits: bool = True) -> Clip:
    """The file's motion as a Clip on ``rig`` (see the module docstring for the method).

    bone_map: file bone -> rig bone, over the built-in maps. ground: lift/lower the clip so
    its lowest foot point touches z = 0 (skipped for this project's own exports). limits:
    clamp the hinge angles to the rig's limits (the physics' poses: what the simulation and
    its goals use); False keeps the file's angles beyond them (a kinematic import: the root,
    its scale and the ground shift stay the clamped clip's, so the two differ only in the
    hinges the clamp moved and the bones below them).
    """
    sk = rig_skeleton(rig)
    legs = tuple(b.name for b in sk.rig.bones if b.group == "legs")
    mapping = resolve_bone_map(m.names, sk.names, bone_map, source=m.source, root=sk.names[0],
                               required=legs, skeleton=(m.parents, m.rest_pos, m.tips))
    idx = {r: m.names.index(s) for r, s in mapping.rig_to_source.items()}
    axes = source_axes(m, idx)
    scale = leg_scale(m, idx, sk)
    same = same_skeleton(m, idx, sk, axes, scale)
    m, dropped = (m, False) if same else drop_lead_in(m)
    align = rest_alignment(m, idx, sk, axes)
    qpos, hips, clamped = solve_tree(m, idx, sk, axes, align)
    scale, unit, unit_note = _root(m, idx, sk, axes, hips, qpos, scale)
    shift, lift = _ground(sk.rig, qpos, m.fps) if ground and not same else (0.0, [])
    if not limits and clamped:
        qpos[:, 7:] = solve_tree(m, idx, sk, axes, align, limits=False)[0][:, 7:]
    report = _report(mapping, clamped, scale, unit, unit_note, shift, same, m)
    report["ground_lift"] = {"fps": m.fps, "frames": lift}
    notes = {"retarget": {**report, "dropped_first_frame": dropped},
             "source": {"format": m.fmt, "joints": len(m.names), "fps": m.fps,
                        "frames": m.n_frames, **m.info}}
    return Clip(name or m.info.get("animation") or "clip", sk.rig.name, m.fps, qpos,
                source=m.source, notes=notes)


def solve_tree(m: SourceMotion, idx: dict[str, int], sk: RigSkeleton, axes: Rotation,
               align: list[Rotation], *, limits: bool = True) -> tuple[np.ndarray, Rotation, dict]:
    """qpos (F, 7 + J) with the root rotation and clamped hinge angles filled (root position
    left 0), the root's world rotations (F,), and the clamp report (joint -> max_deg, frames).
    With ``limits=False`` the angles are not clamped (the report still says what would be)."""
    qpos = np.zeros((m.n_frames, 7 + sk.rig.n_joints))
    root = _target(m, idx, sk.names[0], axes, align[0])
    world = [root if root is not None else Rotation.identity(m.n_frames)]
    clamped: dict[str, dict[str, float]] = {}
    for b in range(1, len(sk.names)):
        target = _target(m, idx, sk.names[b], axes, align[b])
        angles = np.zeros((m.n_frames, len(sk.axes[b])))
        if target is not None and len(sk.axes[b]):
            raw = solve_hinges(world[sk.parent[b]].inv() * target, sk.axes[b], sk.ranges[b])
            angles = np.clip(raw, sk.ranges[b][:, 0], sk.ranges[b][:, 1])
            _report_clamp(clamped, sk, b, raw, angles)
            angles = angles if limits else raw
        qpos[:, sk.qidx[b]] = angles
        world.append(world[sk.parent[b]] * hinge_rotation(sk.axes[b], angles))
    qpos[:, 3:7] = world[0].as_quat(scalar_first=True)
    return qpos, world[0], clamped


def _target(m: SourceMotion, idx: dict[str, int], bone: str, axes: Rotation, align: Rotation
            ) -> Rotation | None:
    """T_b(f) = A G_s(f) G_s(rest)^-1 A^-1 C_b, or None for an unmapped bone."""
    if bone not in idx:
        return None
    s = idx[bone]
    delta = Rotation.from_quat(m.rot[:, s]) * Rotation.from_quat(m.rest_rot[s]).inv()
    return axes * delta * axes.inv() * align


def _report_clamp(out: dict, sk: RigSkeleton, b: int, raw: np.ndarray, kept: np.ndarray) -> None:
    excess = np.abs(raw - kept)
    for k, j in enumerate(sk.qidx[b]):
        if excess[:, k].max() > 1e-9:
            out[sk.rig.joint_names[j - 7]] = {
                "max_deg": round(float(np.degrees(excess[:, k].max())), 3),
                "frames": int((excess[:, k] > 1e-9).sum())}


def _root(m: SourceMotion, idx: dict[str, int], sk: RigSkeleton, axes: Rotation,
          hips: Rotation, qpos: np.ndarray, scale: float | None) -> tuple[float, float, str]:
    """Fill qpos[:, :3] (the rig's Hips position); returns (the root scale used: the leg
    ratio, else the unit; metres per file unit; how the unit was found)."""
    legs = [b for b in ("LeftUpperLeg", "RightUpperLeg") if b in idx]
    if len(legs) == 2:
        centre = m.pos[:, [idx[b] for b in legs]].mean(axis=1)
        rest_centre = m.rest_pos[[idx[b] for b in legs]].mean(axis=0)
        offset = np.mean([sk.rest_pos[sk.bone_index(b)] - sk.rest_pos[0] for b in legs], axis=0)
    else:
        centre, rest_centre, offset = m.pos[:, idx["Hips"]], m.rest_pos[idx["Hips"]], np.zeros(3)
    feet = [idx[b] for b in ("LeftFoot", "RightFoot") if b in idx]
    foot_z = min(axes.apply(m.rest_pos[feet])[:, 2]) if feet else axes.apply(rest_centre)[2] - 1
    hip_height = float(axes.apply(rest_centre)[2] - foot_z)
    unit, unit_note = (m.unit, "given") if m.unit else guess_unit(max(hip_height, 1e-9))
    scale = scale or unit
    qpos[:, :3] = scale * axes.apply(centre) - hips.apply(offset)
    return float(scale), float(unit), unit_note


def leg_scale(m: SourceMotion, idx: dict[str, int], sk: RigSkeleton) -> float | None:
    """s = rig leg length / file leg length (hip -> knee -> ankle at rest), None if unknown."""
    rig_leg = _leg_length(sk.rest_pos, {n: i for i, n in enumerate(sk.names)})
    src_leg = _leg_length(m.rest_pos, idx)
    return rig_leg / src_leg if src_leg and rig_leg else None


def same_skeleton(m: SourceMotion, idx: dict[str, int], sk: RigSkeleton, axes: Rotation,
                  scale: float | None) -> bool:
    """Whether the file's rest skeleton is the rig's (every bone mapped, every rest joint
    within SAME_SKELETON_M of the rig's after turning and scaling): our own exports."""
    if scale is None or len(idx) != len(sk.names):
        return False
    rel = axes.apply(m.rest_pos[list(idx.values())] - m.rest_pos[idx["Hips"]]) * scale
    rig_rel = sk.rest_pos[[sk.bone_index(b) for b in idx]] - sk.rest_pos[0]
    return float(np.abs(rel - rig_rel).max()) < SAME_SKELETON_M


def _ground(rig: Rig, qpos: np.ndarray, fps: float) -> tuple[float, list[list[float]]]:
    """Put ``qpos`` (F, 7 + J) on the ground in place (``grounding``): the constant shift (m)
    and the lifted frames' bumps ``[frame, depth_m]``."""
    from pipeline.clips import grounding

    low = grounding.lowest_points(rig, qpos)
    shift = grounding.ground_shift(low)
    bumps = grounding.sinking_bumps(low + shift)
    qpos[:, 2] += shift + grounding.lift_at(bumps, np.arange(len(qpos)), fps)
    return shift, bumps


def _report(mapping: BoneMapping, clamped: dict, scale: float, unit: float, unit_note: str,
            shift: float, same: bool, m: SourceMotion) -> dict:
    """``notes["retarget"]``: the mapping, scales, ground shift and clamping summary."""
    return {"map": mapping.kind, "found": mapping.found, "guessed": list(mapping.guessed),
            "guess_notes": list(mapping.notes), "mapped": dict(mapping.rig_to_source),
            "unmapped": list(mapping.unmapped), "unused": list(mapping.unused),
            "coverage": mapping.coverage, "scale": scale, "unit_m": unit, "unit": unit_note,
            "ground_shift_m": round(shift, 6), "same_skeleton": same, "clamped": clamped,
            "clamped_joints": len(clamped),
            "max_clamp_deg": max((c["max_deg"] for c in clamped.values()), default=0.0),
            "height_m": round(float(np.ptp(m.rest_pos, axis=0).max()) * unit, 4)}
