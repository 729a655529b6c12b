"""Clip frames -> the arrays the metrics and the skeleton drawing need (MuJoCo kinematics).

``ClipKinematics.of(rig, qpos)`` runs ``mj_kinematics`` on the rig's base model for every frame
and keeps, per frame: bone world positions (root first, ``rig.bones`` order), the world corners
of every foot box, the lowest point of the whole body, and the bone-to-parent segments for
drawing. Lowest points per geom: box corners; sphere, capsule and cylinder ends minus their
radius; anything else its bounding sphere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


@dataclass(frozen=True)
class ClipKinematics:
    """body_pos (F, B, 3), foot_points (F, feet, P, 3), lowest_z (F,), parents (B,) with -1 for
    the root: bone i's parent bone index."""

    body_pos: np.ndarray
    foot_points: np.ndarray
    lowest_z: np.ndarray
    parents: np.ndarray

    @classmethod
    def of(cls, rig, qpos: np.ndarray) -> "ClipKinematics":
        import mujoco

        model = rig.base_model()
        data = mujoco.MjData(model)
        body_ids = np.array([model.body(b.body).id for b in rig.bones])
        foot_geoms = [_box_geoms(model, model.body(f).id) for f in rig.feet]
        body_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0]
        pos, feet, low = [], [], []
        for q in np.atleast_2d(np.asarray(qpos, float)):
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            pos.append(data.xpos[body_ids].copy())
            feet.append([np.concatenate([_box_corners(model, data, g) for g in geoms])
                         for geoms in foot_geoms])
            low.append(min(_geom_bottom(model, data, g) for g in body_geoms))
        names = [b.name for b in rig.bones]
        parents = np.array([names.index(b.parent) if b.parent else -1 for b in rig.bones])
        return cls(np.array(pos), np.array(feet), np.array(low), parents)


def _box_geoms(model, body: int) -> list[int]:
    import mujoco

    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
    boxes = [g for g in geoms if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX]
    return boxes or geoms


def _box_corners(model, data, g: int) -> np.ndarray:
    """(8, 3) world corners of geom g's box (its bounding box for other types)."""
    return data.geom_xpos[g] + (_SIGNS * model.geom_size[g]) @ data.geom_xmat[g].reshape(3, 3).T


def _geom_bottom(model, data, g: int) -> float:
    """Lowest world z (m) of geom g."""
    import mujoco

    kind, size = model.geom_type[g], model.geom_size[g]
    centre, axis = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)[:, 2]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return float(_box_corners(model, data, g)[:, 2].min())
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return float(centre[2] - size[0])
    if kind in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
        return float(centre[2] - abs(axis[2]) * size[1] - size[0])
    return float(centre[2] - model.geom_rbound[g])
