"""A character file's own skeleton, as the source-skeleton export writes it back.

``file_skeleton(path)`` reads a glTF/GLB or BVH file's joints (the same joints, in the same
order, as the importer's ``SourceMotion``) with what is needed to animate them again:

- glTF: each joint's node, the static world transform of a joint's parent when that parent is
  not a joint (an ``Armature`` node with its scale and Z-up turn), the nodes' default TRS;
- BVH: the parsed hierarchy (names, OFFSETs, channel order, End Sites).

``local_pose(animation, times)`` samples one of the file's animations at any times (s, from
the animation's start) as every joint's local rotation (scipy x y z w), translation and scale,
relative to its parent, in the file's units; ``world(pose)`` composes them into (T, N, 4, 4)
world matrices in the file's frame, the frame the importer's world positions use.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.errors import ClipError


@dataclass(frozen=True, eq=False)
class LocalPose:
    """Per frame and joint: rot (T, N, 4, scipy x y z w), pos (T, N, 3), scale (T, N, 3)."""

    rot: np.ndarray
    pos: np.ndarray
    scale: np.ndarray


@dataclass(frozen=True, eq=False)
class FileSkeleton:
    """One file's joints (see the module docstring). ``parents``: joint index or -1;
    ``base`` (N, 4, 4): the world transform a parentless joint hangs from (identity for BVH);
    ``nodes``: each joint's glTF node (None for BVH); ``source``: the GltfDoc or BvhFile."""

    path: str
    fmt: str
    names: tuple[str, ...]
    parents: tuple[int, ...]
    base: np.ndarray
    nodes: tuple[int, ...] | None
    source: object

    @property
    def n_joints(self) -> int:
        return len(self.names)

    def local_pose(self, animation: str | None, times: np.ndarray) -> LocalPose:
        """The animation's local joint transforms at ``times`` (s from its first key/frame,
        clamped to its extent)."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        if self.fmt == "gltf":
            return _gltf_pose(self, animation, times)
        return _bvh_pose(self, times)

    def world(self, pose: LocalPose) -> np.ndarray:
        """(T, N, 4, 4) world matrices of the joints, parents before children."""
        local = trs_matrices(pose.pos, pose.rot, pose.scale)
        out = np.empty_like(local)
        for j in range(self.n_joints):  # joints are listed parents first (checked on load)
            p = self.parents[j]
            out[:, j] = (out[:, p] if p >= 0 else self.base[j]) @ local[:, j]
        return out

    def parent_world(self, world: np.ndarray, j: int) -> np.ndarray:
        """(T, 4, 4) world transform joint j hangs from."""
        p = self.parents[j]
        return world[:, p] if p >= 0 else np.broadcast_to(self.base[j], world[:, j].shape)


def trs_matrices(pos: np.ndarray, rot: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """(..., 4, 4) T R S matrices from (..., 3), (..., 4) and (..., 3)."""
    shape = pos.shape[:-1]
    m = np.zeros((*shape, 4, 4))
    m[..., :3, :3] = (Rotation.from_quat(rot.reshape(-1, 4)).as_matrix().reshape(*shape, 3, 3)
                      * scale[..., None, :])
    m[..., :3, 3] = pos
    m[..., 3, 3] = 1.0
    return m


@functools.lru_cache(maxsize=8)
def _cached(path: str, mtime_ns: int) -> FileSkeleton:
    from pipeline.clips.gltf import clip_file_kind

    return _gltf_skeleton(path) if clip_file_kind(path) == "gltf" else _bvh_skeleton(path)


def file_skeleton(path: str | Path) -> FileSkeleton:
    """The skeleton of a glTF/GLB or BVH file (cached per path and modification time)."""
    path = Path(path)
    try:
        mtime = path.stat().st_mtime_ns
    except OSError as exc:
        raise ClipError(f"cannot read the file: {exc.strerror}", source=str(path)) from None
    return _cached(str(path), mtime)


def _gltf_skeleton(path: str) -> FileSkeleton:
    from pipeline.clips.gltf import _default_locals, _globals, _joints, _matrices, read_gltf

    doc = read_gltf(path)
    joints, _ = _joints(doc)
    pos_of = {node: k for k, node in enumerate(joints)}
    parents = []
    for node in joints:
        p = doc.parents[node]
        while p >= 0 and p not in pos_of:
            p = doc.parents[p]
        parents.append(pos_of.get(p, -1))
    if any(p >= j for j, p in enumerate(parents)):
        raise ClipError("the skin lists a joint before its parent joint; the source-skeleton "
                        "export needs parents first", source=path, field="skins.joints")
    default_world = _globals(doc, _matrices(_default_locals(doc)[None]))[0]
    base = np.tile(np.eye(4), (len(joints), 1, 1))
    for k, node in enumerate(joints):
        p = doc.parents[node]
        if parents[k] < 0 and p >= 0:
            base[k] = default_world[p]
        elif parents[k] >= 0 and p != joints[parents[k]]:
            raise ClipError(f"joint {doc.node_name(node)!r} hangs from its parent joint through "
                            "a node that is not a joint; not supported by the source-skeleton "
                            "export", source=path, field=f"nodes[{node}]")
    from pipeline.clips.gltf import _unique

    names = tuple(_unique([doc.node_name(n) for n in joints]))
    return FileSkeleton(path, "gltf", names, tuple(parents), base, tuple(joints), doc)


def _gltf_pose(sk: FileSkeleton, animation: str | None, times: np.ndarray) -> LocalPose:
    from pipeline.clips.gltf import _channels, _default_locals, pick_animation, sample_channel

    doc = sk.source
    a = pick_animation(doc, animation)
    chans = _channels(doc, a)
    t0 = min((float(c[2][0]) for c in chans), default=0.0)
    trs = np.repeat(_default_locals(doc)[None][:, list(sk.nodes)], len(times), axis=0)
    column = {node: k for k, node in enumerate(sk.nodes)}
    slot = {"translation": slice(0, 3), "rotation": slice(3, 7), "scale": slice(7, 10)}
    for node, path, key_times, values, mode in chans:
        if node in column:
            trs[:, column[node], slot[path]] = sample_channel(key_times, values, mode, path,
                                                              t0 + times)
    return LocalPose(trs[..., 3:7].copy(), trs[..., 0:3].copy(), trs[..., 7:10].copy())


def _bvh_skeleton(path: str) -> FileSkeleton:
    from pipeline.clips.bvh import read_bvh

    bvh = read_bvh(path)
    names = tuple(j.name for j in bvh.joints)
    parents = tuple(j.parent for j in bvh.joints)
    return FileSkeleton(path, "bvh", names, parents, np.tile(np.eye(4), (len(names), 1, 1)),
                        None, bvh)


def _bvh_pose(sk: FileSkeleton, times: np.ndarray) -> LocalPose:
    from pipeline.clips.bvh import _local
    from pipeline.clips.gltf import _slerp

    bvh = sk.source
    frames = bvh.frames
    # frames at the importer's key rate (``BvhFile.fps``: 1 / Frame Time, snapped to a whole
    # rate when within 1e-4 of one, as ".0083333" is to 120 Hz), so a time means one pose
    x = np.clip(times * bvh.fps, 0.0, len(frames) - 1)
    k0 = np.minimum(np.floor(x).astype(int), len(frames) - 1)
    k1 = np.minimum(k0 + 1, len(frames) - 1)
    u = x - k0
    T, N = len(times), sk.n_joints
    rot, pos = np.zeros((T, N, 4)), np.zeros((T, N, 3))
    for i, j in enumerate(bvh.joints):
        r, t = _local(j, frames)
        q = r.as_quat().reshape(-1, 4)
        rot[:, i] = _slerp(q[k0], q[k1], u)
        pos[:, i] = t[k0] + u[:, None] * (t[k1] - t[k0])
    return LocalPose(rot, pos, np.ones((T, N, 3)))


def rotation_of(m: np.ndarray) -> Rotation:
    """The rotation part of (..., 4, 4) matrices (scale divided out), flattened."""
    r = m[..., :3, :3] / np.linalg.norm(m[..., :3, :3], axis=-2, keepdims=True)
    return Rotation.from_matrix(r.reshape(-1, 3, 3))
