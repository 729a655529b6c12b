"""The rig's skeleton and a clip's pose as the exporters write them (Y up, +Z forward, metres).

The rig lives in MuJoCo's frame: Z up, the character faces +X, its left is +Y. glTF requires
Y up and puts a character's front towards +Z (so its left is +X); BVH has no rule, and Blender,
MotionBuilder and Unity read it Y up, so both files use the glTF frame. The change of frame is
the cyclic permutation ``g = (r_y, r_z, r_x)`` (a proper rotation, ``TO_YUP``): vectors map as
``g = TO_YUP r`` and rotations as ``R_g = TO_YUP R_r TO_YUP^T``. The rig's T-pose (zero angles)
is the rest/bind pose of every exported skeleton; bones have no rest rotation, so a bone's
animated rotation is the product of its hinges, and the root's is the clip's root quaternion.

BVH channels: a bone's rotation channels follow its hinges, so each channel *is* one rig
muscle axis (Spine: ``Xrotation Zrotation Yrotation`` = bend, side, twist, signed as the rig's
axes); a 1-hinge joint (knee, elbow, ankle) gets its hinge axis first and two zero channels.
The root uses ``Yrotation Xrotation Zrotation`` (yaw, pitch, roll), decomposed with scipy.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.clips.clip import Clip
from pipeline.clips.retarget import RigSkeleton, local_rotations, rig_skeleton

TO_YUP = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
R_TO_YUP = Rotation.from_matrix(TO_YUP)
ROOT_ORDER = "YXZ"


def to_yup(v: np.ndarray) -> np.ndarray:
    """Rig-frame vectors (..., 3) in the Y-up export frame."""
    return np.asarray(v) @ TO_YUP.T


@dataclass(frozen=True, eq=False)
class ExportSkeleton:
    """The rig's bones in the export frame: names, parent index (-1 root), rest translation
    from the parent (B, 3; the root's is its rest position), bind positions (B, 3, world), the
    BVH rotation order and hinge signs per bone, and End Site offsets for leaves (or None)."""

    rig: str
    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray
    bind_pos: np.ndarray
    bvh_orders: tuple[str, ...]
    bvh_signs: tuple[np.ndarray, ...]
    end_sites: tuple[np.ndarray | None, ...]

    @property
    def children(self) -> list[list[int]]:
        kids: list[list[int]] = [[] for _ in self.names]
        for b, p in enumerate(self.parents):
            if p >= 0:
                kids[p].append(b)
        return kids


@functools.lru_cache(maxsize=4)
def export_skeleton(rig: str) -> ExportSkeleton:
    """The rig's export skeleton (cached)."""
    from pipeline.export.mesh import bone_extents

    sk = rig_skeleton(rig)
    parents = tuple(int(p) for p in sk.parent)
    offsets = np.array([sk.rest_pos[b] - (sk.rest_pos[p] if p >= 0 else 0.0)
                        for b, p in enumerate(parents)])
    orders, signs = zip(*[_bvh_order(sk, b) for b in range(len(sk.names))])
    extents = bone_extents(rig)
    has_child = {p for p in parents if p >= 0}
    ends = tuple(None if b in has_child else to_yup(_end_site(*extents[b]))
                 for b in range(len(sk.names)))
    return ExportSkeleton(rig, sk.names, parents, to_yup(offsets), to_yup(sk.rest_pos),
                          tuple(orders), tuple(signs), ends)


def _bvh_order(sk: RigSkeleton, b: int) -> tuple[str, np.ndarray]:
    """Rotation order matching bone b's hinges (export frame) and each hinge's sign; ('ZXY',
    []) when some hinge axis is not a coordinate axis (then ``bvh_rotations`` decomposes)."""
    if b == 0:
        return ROOT_ORDER, np.ones(3)
    letters, signs = [], []
    for axis in to_yup(sk.axes[b]):
        k = int(np.argmax(np.abs(axis)))
        if abs(abs(axis[k]) - 1.0) > 1e-9 or "XYZ"[k] in letters:
            return "ZXY", np.array([])
        letters.append("XYZ"[k])
        signs.append(np.sign(axis[k]))
    letters += [c for c in "XYZ" if c not in letters]
    return "".join(letters), np.array(signs + [0.0] * (3 - len(signs)))


def _end_site(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """A leaf's tip (rig frame, from its origin): the centre of its geometry's box pushed to
    the farther face along the box's longest side (toe tip, finger tip, top of the head)."""
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    k = int(np.argmax(half))
    tip = centre.copy()
    tip[k] = hi[k] if abs(hi[k]) >= abs(lo[k]) else lo[k]
    return tip


@dataclass(frozen=True, eq=False)
class ExportPose:
    """A clip in the export frame: root translation (F, 3, m) and every bone's rotation
    relative to its parent (F, B, 4, scipy x y z w; the root's relative to the world)."""

    root_pos: np.ndarray
    local_rot: np.ndarray
    fps: float

    @property
    def n_frames(self) -> int:
        return self.root_pos.shape[0]


def export_pose(clip: Clip) -> ExportPose:
    """The clip's frames converted to the export frame (quaternions sign-continuous)."""
    sk = rig_skeleton(clip.rig)
    rots = [R_TO_YUP * r * R_TO_YUP.inv() for r in local_rotations(sk, clip.qpos)]
    quats = np.stack([r.as_quat() for r in rots], axis=1)
    for f in range(1, len(quats)):  # keep LINEAR interpolation on the short arc
        flip = np.sum(quats[f] * quats[f - 1], axis=1) < 0
        quats[f, flip] *= -1
    return ExportPose(to_yup(clip.qpos[:, :3]), quats, clip.fps)


def bvh_rotations(clip: Clip, skel: ExportSkeleton) -> list[np.ndarray]:
    """Per bone, its BVH rotation channel values (F, 3, degrees) in ``skel.bvh_orders``."""
    sk = rig_skeleton(clip.rig)
    out = []
    for b in range(len(skel.names)):
        order, signs = skel.bvh_orders[b], skel.bvh_signs[b]
        if b == 0 or signs.size == 0:
            rot = local_rotations(sk, clip.qpos)[b]
            rot_g = R_TO_YUP * rot * R_TO_YUP.inv()
            angles = np.unwrap(rot_g.as_euler(order), axis=0)
        else:
            angles = np.zeros((clip.n_frames, 3))
            n = len(sk.qidx[b])
            angles[:, :n] = clip.qpos[:, sk.qidx[b]] * signs[:n]
        out.append(np.degrees(angles))
    return out
