"""A visible, rigidly skinned mesh of the rig, built from its collision capsules/boxes.

Every MuJoCo geom of a bone body (capsule, box, sphere, cylinder, ellipsoid) becomes a
``trimesh`` primitive placed at the rig's rest pose (T-pose, Z up) and converted to the export
frame (Y up, +Z forward, metres). Each vertex is bound to its bone with weight 1, so the skin is
exactly the simulated body. The ground plane (world body) is skipped.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from pipeline.clips.retarget import rig_skeleton

CAPSULE_COUNT = (16, 8)  # trimesh capsule resolution: around, along each cap
SPHERE_SUBDIVISIONS = 2


@dataclass(frozen=True, eq=False)
class RigMesh:
    """positions/normals (V, 3, export frame, bind pose), faces (T, 3), bone (V,) index,
    colors (V, 4) linear RGBA from the geoms' rgba."""

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    bone: np.ndarray
    colors: np.ndarray


def _primitive(gtype: int, size: np.ndarray) -> trimesh.Trimesh | None:
    g = mujoco.mjtGeom
    if gtype == g.mjGEOM_CAPSULE:
        return trimesh.creation.capsule(height=2 * size[1], radius=size[0],
                                        count=list(CAPSULE_COUNT))
    if gtype == g.mjGEOM_BOX:
        return trimesh.creation.box(extents=2 * size[:3])
    if gtype == g.mjGEOM_SPHERE:
        return trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=size[0])
    if gtype == g.mjGEOM_CYLINDER:
        return trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=16)
    if gtype == g.mjGEOM_ELLIPSOID:
        mesh = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=1.0)
        mesh.apply_scale(size[:3])
        return mesh
    return None


def _parts(rig: str) -> list[tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """(bone, vertices, normals, faces, rgba) per geom, vertices in the bone's body frame."""
    sk = rig_skeleton(rig)
    model = sk.rig.base_model()
    body_to_bone = {model.body(b.body).id: i for i, b in enumerate(sk.rig.bones)}
    out = []
    for g in range(model.ngeom):
        bone = body_to_bone.get(int(model.geom_bodyid[g]))
        mesh = _primitive(int(model.geom_type[g]), model.geom_size[g]) if bone is not None else None
        if mesh is None:
            continue
        rot = Rotation.from_quat(model.geom_quat[g], scalar_first=True)
        verts = rot.apply(np.array(mesh.vertices, dtype=float)) + model.geom_pos[g]
        normals = rot.apply(np.array(mesh.vertex_normals, dtype=float))
        out.append((bone, verts, normals, np.asarray(mesh.faces), model.geom_rgba[g].copy()))
    return out


@functools.lru_cache(maxsize=4)
def rig_mesh(rig: str) -> RigMesh:
    """The rig's skinned mesh in the export frame at the bind (rest) pose (cached)."""
    from pipeline.export.skeleton import to_yup

    sk = rig_skeleton(rig)
    pos, nrm, faces, bone, col = [], [], [], [], []
    base = 0
    for b, verts, normals, tris, rgba in _parts(rig):
        pos.append(to_yup(verts + sk.rest_pos[b]))
        nrm.append(to_yup(normals))
        faces.append(tris + base)
        bone.append(np.full(len(verts), b))
        col.append(np.tile(rgba, (len(verts), 1)))
        base += len(verts)
    normals = np.concatenate(nrm)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return RigMesh(np.concatenate(pos), normals, np.concatenate(faces), np.concatenate(bone),
                   np.concatenate(col))


def bone_extents(rig: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per bone, the (low, high) corners of its geometry's box in its body frame (rig frame,
    metres); a bone without geometry gets a 1 cm box."""
    n = len(rig_skeleton(rig).names)
    lo, hi = [np.full(3, np.inf) for _ in range(n)], [np.full(3, -np.inf) for _ in range(n)]
    for b, verts, _, _, _ in _parts(rig):
        lo[b] = np.minimum(lo[b], verts.min(axis=0))
        hi[b] = np.maximum(hi[b], verts.max(axis=0))
    return [(l, h) if np.all(np.isfinite(l)) else (np.full(3, -0.005), np.full(3, 0.005))
            for l, h in zip(lo, hi)]
