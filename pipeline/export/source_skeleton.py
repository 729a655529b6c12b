"""A rig clip written back onto a character file's own skeleton (``[export] skeleton = "source"``).

The inverse of the import retarget (``pipeline/clips/retarget.py``, ``docs/clips.md``), for the
file's joints (``file_skeleton.py``), frame by frame (``docs/export.md``, *On the source
skeleton*):

- a **mapped** joint s (driving rig bone b) gets the world rotation
  ``G_s = A^-1 W_b C_b^-1 A G_s(rest)`` (W_b the rig bone's world rotation, A the file-to-rig
  axes, C_b the rest-pose alignment), as a local rotation under its parent's achieved world
  rotation, times a *residual*: what the retarget cannot carry (a knee's sideways swing, an
  angle clamped to the rig's limits). The residual is the source clip's at the leave time and
  the target clip's at the enter time (each measured by reconstructing the state clip's own rig
  pose), blended between them, so the first frame is exactly the file's source pose and the
  last exactly its target pose;
- an **unmapped** joint (fingers, toes, neck, spine segments, twist bones) takes its local
  transform from the source animation running on from the leave time, blended into the target
  animation running up to the enter time, with the weight ``w = 10u^3 - 15u^4 + 6u^5`` (u the
  clip's progress, 0 to 1): no snap at either end, in pose or velocity;
- the **hips** joint is placed so that the file's hip centre (the upper legs' mid-point) lands
  where the rig's does, divided by the import's leg scale (rig leg / file leg: the
  character's own size) and with the import's ground shift undone;
- a mapped joint that does not hang below the joint of its rig parent (RobotExpressive's feet
  hang from its root, as IK targets) is placed where its rig parent's joint carries it at rest.

``source_pose(frame, qpos, src, tgt, w)`` does it for any frames, with per-frame source and
target times, so the transition, its preview and the library use one function.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.clips.retarget import (
    leg_scale, local_rotations, rest_alignment, rig_skeleton, source_axes,
)
from pipeline.export.file_skeleton import FileSkeleton, LocalPose, file_skeleton, rotation_of


@dataclass(frozen=True, eq=False)
class SourceFrame:
    """How one file's skeleton relates to the rig: joint of each mapped rig bone (``idx``),
    the axes A, per rig bone C_b, the leg scale s (rig m per file unit), the upper-leg joints,
    and the mapped joints placed from their rig parent's joint (``detached``: joint -> that
    joint) and the file's rest pose (world rotations and positions)."""

    skel: FileSkeleton
    rig: str
    idx: dict[str, int]
    bone_of: dict[int, int]
    axes: Rotation
    align: tuple[Rotation, ...]
    scale: float
    legs: tuple[int, ...]
    detached: dict[int, int]
    rest_rot: Rotation
    rest_pos: np.ndarray


@dataclass(frozen=True, eq=False)
class StatePose:
    """A state clip at per-frame times: the file's local pose and the rig clip's qpos there
    (T, 7 + J), the import's height change there (rig metres, (T,):
    ``grounding.ground_offset``), and ``beyond`` (T, 7 + J): the rig angles of the file's
    own pose there (``rig_angles``: past the rig's limits, and not interpolated between the
    clip's frames) less the clip's (rad; root columns 0)."""

    local: LocalPose
    qpos: np.ndarray
    shift: np.ndarray
    beyond: np.ndarray


def join_poses(poses: list[StatePose]) -> StatePose:
    """The state poses' frames one after the other (each field joined along the frames)."""
    if len(poses) == 1:
        return poses[0]
    local = LocalPose(*(np.concatenate([getattr(p.local, f) for p in poses])
                        for f in ("rot", "pos", "scale")))
    return StatePose(local, *(np.concatenate([getattr(p, f) for p in poses])
                              for f in ("qpos", "shift", "beyond")))


def _descends(parents, j: int, ancestor: int) -> bool:
    j = parents[j]
    while j >= 0:
        if j == ancestor:
            return True
        j = parents[j]
    return False


def source_frame(path: str, animation: str | None, rig: str,
                 bone_map: tuple[tuple[str, str], ...] = ()) -> SourceFrame:
    """The file's relation to the rig, by the importer's own steps (same map, same A, C_b);
    cached per file modification time."""
    from pathlib import Path

    return _source_frame(str(path), Path(path).stat().st_mtime_ns, animation, rig,
                         tuple(bone_map))


@functools.lru_cache(maxsize=8)
def _source_frame(path: str, _mtime_ns: int, animation: str | None, rig: str,
                  bone_map: tuple[tuple[str, str], ...]) -> SourceFrame:
    from pipeline.clips.bonemaps import resolve_bone_map
    from pipeline.clips.bvh import bvh_motion
    from pipeline.clips.gltf import gltf_motion

    skel = file_skeleton(path)
    motion = gltf_motion(skel.source, animation) if skel.fmt == "gltf" else bvh_motion(skel.source)
    sk = rig_skeleton(rig)
    legs_bones = tuple(b.name for b in sk.rig.bones if b.group == "legs")
    mapping = resolve_bone_map(motion.names, sk.names, dict(bone_map) or None,
                               source=motion.source, root=sk.names[0], required=legs_bones,
                               skeleton=(motion.parents, motion.rest_pos, motion.tips))
    idx = {r: motion.names.index(s) for r, s in mapping.rig_to_source.items()}
    axes = source_axes(motion, idx)
    align = rest_alignment(motion, idx, sk, axes)
    detached = {}
    for bone, j in idx.items():
        b = sk.bone_index(bone)
        parent_bone = sk.names[sk.parent[b]] if sk.parent[b] >= 0 else None
        if parent_bone in idx and not _descends(skel.parents, j, idx[parent_bone]):
            detached[j] = idx[parent_bone]
    return SourceFrame(skel, rig, idx, {j: sk.bone_index(r) for r, j in idx.items()}, axes,
                       tuple(align), float(leg_scale(motion, idx, sk)),
                       tuple(idx[b] for b in ("LeftUpperLeg", "RightUpperLeg")), detached,
                       Rotation.from_quat(motion.rest_rot), motion.rest_pos.copy())


def rig_angles(frame: SourceFrame, local: LocalPose) -> np.ndarray:
    """(T, J) the rig's hinge angles for the file poses ``local`` (T frames), solved as the
    importer solves them (``retarget.solve_tree``) but without the rig's limits and at these
    very times: the rig pose the file's own pose maps to, where a clip sampled between its
    frames interpolates angles."""
    from pipeline.clips.retarget import SourceMotion, solve_tree

    skel = frame.skel
    world = skel.world(local)
    T, N = world.shape[:2]
    rot = rotation_of(world).as_quat().reshape(T, N, 4)
    motion = SourceMotion(skel.names, skel.parents, frame.rest_pos,
                          frame.rest_rot.as_quat(), world[..., :3, 3], rot, 1.0, skel.path,
                          skel.fmt)
    return solve_tree(motion, frame.idx, rig_skeleton(frame.rig), frame.axes,
                      list(frame.align), limits=False)[0][:, 7:]


def carried_beyond(src: StatePose, tgt: StatePose, w: np.ndarray) -> np.ndarray:
    """(T, 7 + J) the source's angles past the rig's limits blended into the target's by
    ``w`` (T,): what a transition on the source skeleton adds to the rig's hinge angles."""
    return (1.0 - w)[:, None] * src.beyond + w[:, None] * tgt.beyond


def smooth_weight(n: int) -> np.ndarray:
    """(n,) quintic smoothstep from 0 to 1 (zero slope and curvature at both ends)."""
    u = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
    return u ** 3 * (10 - 15 * u + 6 * u * u)


def _slerp_rows(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Row-wise slerp of (T, N, 4) quaternions by (T,) weights."""
    from pipeline.clips.gltf import _slerp

    T, N = a.shape[:2]
    return _slerp(a.reshape(-1, 4), b.reshape(-1, 4), np.repeat(w, N)).reshape(T, N, 4)


def blend(a: LocalPose, b: LocalPose, w: np.ndarray) -> LocalPose:
    """Per frame, ``a`` blended into ``b`` by ``w`` (slerp for rotations)."""
    return LocalPose(_slerp_rows(a.rot, b.rot, w), a.pos + w[:, None, None] * (b.pos - a.pos),
                     a.scale + w[:, None, None] * (b.scale - a.scale))


def _rig_world(frame: SourceFrame, qpos: np.ndarray) -> list[Rotation]:
    sk = rig_skeleton(frame.rig)
    local = local_rotations(sk, qpos)
    world = []
    for b, rot in enumerate(local):
        world.append(rot if sk.parent[b] < 0 else world[sk.parent[b]] * rot)
    return world


def _hip_centre(frame: SourceFrame, qpos: np.ndarray, world: list[Rotation], shift: np.ndarray
                ) -> np.ndarray:
    """(T, 3) the file's hip centre (file frame and units) where the rig's Hips put it."""
    sk = rig_skeleton(frame.rig)
    offset = np.mean([sk.rest_pos[sk.bone_index(b)] - sk.rest_pos[0]
                      for b in ("LeftUpperLeg", "RightUpperLeg")], axis=0)
    rig_centre = qpos[:, :3] + world[0].apply(offset)
    rig_centre[:, 2] -= shift
    return frame.axes.inv().apply(rig_centre / frame.scale)


class _Build:
    """One pass over the joints, parents first: local rotations and positions -> world."""

    def __init__(self, frame: SourceFrame, desired: dict[int, Rotation], fill: LocalPose):
        self.frame, self.desired, self.fill = frame, desired, fill
        self.rot = fill.rot.copy()
        self.pos = fill.pos.copy()
        self.base: dict[int, Rotation] = {}

    def run(self, offsets: dict[int, Rotation] | None | str) -> np.ndarray:
        """World matrices (T, N, 4, 4); a mapped joint's local rotation is its base (from the
        rig) times ``offsets[j]``, or the fill's own with ``offsets="fill"`` (the file's pose:
        then ``base`` is what the rig gives under the file's own parents)."""
        from pipeline.export.file_skeleton import trs_matrices

        skel = self.frame.skel
        T = self.rot.shape[0]
        world = np.zeros((T, skel.n_joints, 4, 4))
        for j in range(skel.n_joints):
            parent = skel.parent_world(world, j)
            if j in self.desired:
                self.base[j] = rotation_of(parent).inv() * self.desired[j]
                if offsets != "fill":
                    local = self.base[j] * offsets[j] if offsets else self.base[j]
                    self.rot[:, j] = local.as_quat()
            world[:, j] = parent @ trs_matrices(self.pos[:, j], self.rot[:, j],
                                                self.fill.scale[:, j])
        return world

    def place(self, world: np.ndarray, j: int, target: np.ndarray) -> None:
        """Set joint j's local translation so that its world position is ``target`` (T, 3)."""
        parent = self.frame.skel.parent_world(world, j)
        inv = np.linalg.inv(parent)
        self.pos[:, j] = (inv[:, :3, :3] @ target[..., None])[..., 0] + inv[:, :3, 3]


def reconstruct(frame: SourceFrame, qpos: np.ndarray, fill: LocalPose, shift: np.ndarray, *,
                offsets: dict[int, Rotation] | None | str = None,
                pos_offsets: dict[int, np.ndarray] | None = None) -> tuple[LocalPose, _Build]:
    """The file pose for rig frames ``qpos`` (T, 7 + J): mapped joints from the rig (times
    ``offsets``), the others from ``fill``; hips and detached joints placed (plus
    ``pos_offsets``, local translations)."""
    world_rig = _rig_world(frame, qpos)
    A = frame.axes
    desired = {j: A.inv() * world_rig[b] * frame.align[b].inv() * A * frame.rest_rot[j]
               for j, b in frame.bone_of.items()}
    build = _Build(frame, desired, fill)
    world = build.run(offsets)
    hips = frame.idx["Hips"]
    centre = _hip_centre(frame, qpos, world_rig, shift)
    now = world[:, list(frame.legs)][:, :, :3, 3].mean(axis=1)
    build.place(world, hips, world[:, hips, :3, 3] + centre - now)
    if pos_offsets and hips in pos_offsets:
        build.pos[:, hips] += pos_offsets[hips]
    world = build.run(offsets)
    for j, q in frame.detached.items():
        rel = frame.rest_rot[q].inv().apply(frame.rest_pos[j] - frame.rest_pos[q])
        build.place(world, j, world[:, q, :3, 3] + rotation_of(world[:, q]).apply(rel))
        if pos_offsets and j in pos_offsets:
            build.pos[:, j] += pos_offsets[j]
    world = build.run(offsets)
    return LocalPose(build.rot, build.pos, fill.scale), build


def residuals(frame: SourceFrame, state: StatePose) -> tuple[dict, dict]:
    """Per mapped joint, the rotation the rig's hinges cannot carry (base^-1 x the file's
    local: a knee's swing off its hinge, a joint the rig lacks between two mapped ones), and
    per placed joint (hips, detached) the translation left over, at the state's frames. The
    rig pose is the state's with its angles past the limits (``beyond``), so what the limits
    clamp is carried in the rig's own angles (``source_pose``), not here."""
    pose, build = reconstruct(frame, state.qpos + state.beyond, state.local, state.shift,
                              offsets="fill")
    rot = {j: base.inv() * Rotation.from_quat(state.local.rot[:, j])
           for j, base in build.base.items()}
    placed = [frame.idx["Hips"], *frame.detached]
    pos = {j: state.local.pos[:, j] - pose.pos[:, j] for j in placed}
    return rot, pos


def source_pose(frame: SourceFrame, qpos: np.ndarray, src: StatePose, tgt: StatePose,
                w: np.ndarray) -> LocalPose:
    """The file's local pose (T frames) for the rig frames ``qpos`` (T, 7 + J): the source
    state's pose blended into the target's by ``w`` (T,) where the rig does not reach, the rig
    elsewhere. The states' angles past the rig's limits are blended the same way and added to
    ``qpos``'s (the rig frames start and end on the clamped state poses), so the first and
    last frames are the file's own poses, and an import without the limits
    (``load_clip(..., limits=False)``) reads back ``qpos`` plus that blend."""
    qpos = qpos + carried_beyond(src, tgt, w)
    rot_s, pos_s = residuals(frame, src)
    rot_t, pos_t = residuals(frame, tgt)
    offsets = {}
    for j in rot_s:
        a, b = rot_s[j].as_quat(), rot_t[j].as_quat()
        offsets[j] = Rotation.from_quat(_slerp_rows(a[:, None], b[:, None], w)[:, 0])
    pos_offsets = {j: pos_s[j] + w[:, None] * (pos_t[j] - pos_s[j]) for j in pos_s}
    shift = src.shift + w * (tgt.shift - src.shift)
    pose, _ = reconstruct(frame, qpos, blend(src.local, tgt.local, w), shift, offsets=offsets,
                          pos_offsets=pos_offsets)
    return pose
