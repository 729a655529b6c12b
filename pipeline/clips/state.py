"""States taken from clips (thesis 8.2, docs/design.md#states): pose plus velocities by finite
difference.

A ``State`` is the rig's generalized position and velocity and, for the goals, the world
positions and linear velocities of every bone body. Velocities come from a difference over
``window`` seconds: backward (eq. 8.1-8.3) where the clip has that much history, forward where
it does not (a target state at the start of its clip).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from pipeline.clips.clip import Clip
from pipeline.errors import ClipError
from pipeline.rig import Rig


@dataclass(frozen=True, eq=False)
class State:
    """qpos (7 + J,), qvel (6 + J,) in MuJoCo's conventions; body_pos, body_vel (B, 3) world
    positions (m) and linear velocities (m/s) of the rig's bones in ``rig.bones`` order."""

    qpos: np.ndarray
    qvel: np.ndarray
    body_pos: np.ndarray
    body_vel: np.ndarray

    @property
    def root_pos(self) -> np.ndarray:
        return self.qpos[:3]

    def transformed(self, yaw: float, shift: np.ndarray, pivot: np.ndarray) -> "State":
        """The state turned by ``yaw`` (rad, about Z through ``pivot``) then moved by ``shift``."""
        rot = _rot_z(yaw)
        qpos, qvel = self.qpos.copy(), self.qvel.copy()
        qpos[:3] = (self.qpos[:3] - pivot) @ rot.T + pivot + shift
        qz = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        # mju_mulQuat, not place()'s quat_mul: the two round differently in the last bit, and
        # every result made from a placed state (the golden files among them) would move
        mujoco.mju_mulQuat(qpos[3:7], qz, self.qpos[3:7].copy())
        # free-joint qvel: linear velocity in world, angular velocity in the root's local frame
        qvel[:3] = self.qvel[:3] @ rot.T
        body_pos = (self.body_pos - pivot) @ rot.T + pivot + shift
        return State(qpos, qvel, body_pos, self.body_vel @ rot.T)


def _rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions (w, x, y, z), broadcasting over leading axes."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def place(qpos: np.ndarray, yaw: float, shift: np.ndarray, pivot: np.ndarray) -> np.ndarray:
    """A copy of generalized positions ``qpos`` (..., 7 + J) turned by ``yaw`` (rad) about Z
    through ``pivot`` (3,), then moved by ``shift`` (3,) (m): a clip placed in the world."""
    q = np.array(qpos, dtype=float)
    q[..., :3] = (q[..., :3] - pivot) @ _rot_z(yaw).T + pivot + shift
    q[..., 3:7] = quat_mul(np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]), q[..., 3:7])
    return q


def placement_onto(ref: np.ndarray, goal: np.ndarray, *, height: bool = False
                   ) -> tuple[float, np.ndarray, np.ndarray]:
    """``(yaw, shift, pivot)`` for ``place`` that takes the root of pose ``ref`` (7 + J,) onto
    ``goal``'s (7 + J,): turned to its heading about ref's root, moved to its x, y (and z with
    ``height``; else the height is kept)."""
    ref, goal = np.asarray(ref, float), np.asarray(goal, float)
    shift = goal[:3] - ref[:3]
    if not height:
        shift[2] = 0.0
    return heading_of(goal) - heading_of(ref), shift, np.array([ref[0], ref[1], 0.0])


def heading_of(qpos: np.ndarray) -> float:
    """Yaw (rad) of the root's forward axis (+X) projected on the ground plane."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, qpos[3:7])
    fwd = mat.reshape(3, 3)[:, 0]
    return float(np.arctan2(fwd[1], fwd[0]))


class Kinematics:
    """Bone world positions for a rig's generalized positions (one reusable MjData)."""

    def __init__(self, rig: Rig, model: mujoco.MjModel | None = None):
        self.model = model if model is not None else rig.base_model()
        self.data = mujoco.MjData(self.model)
        self.body_ids = np.array([self.model.body(b.body).id for b in rig.bones])

    def body_pos(self, qpos: np.ndarray) -> np.ndarray:
        """(B, 3) world positions of the bone bodies for ``qpos``."""
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.xpos[self.body_ids].copy()


def state_at(clip: Clip, t: float, kin: Kinematics, *, window: float = 0.2,
             field_name: str = "at") -> State:
    """The clip's state at ``t`` (s), velocities by a ``window``-second difference."""
    clip.check_time(t, field_name=field_name)
    if window <= 0:
        raise ClipError(f"velocity window must be > 0 s, got {window}", field="velocity_window")
    q1 = clip.sample(t)
    if t - window >= -1e-12:
        q0, qa, qb = clip.sample(max(t - window, 0.0)), None, None
        qa, qb = q0, q1
    elif t + window <= clip.duration + 1e-12:
        qa, qb = q1, clip.sample(min(t + window, clip.duration))
    else:  # a clip shorter than the window: a still pose
        qa, qb = q1, q1
    qvel = np.zeros(kin.model.nv)
    mujoco.mj_differentiatePos(kin.model, qvel, window, qa, qb)
    pa, pb = kin.body_pos(qa), kin.body_pos(qb)
    return State(q1, qvel, kin.body_pos(q1), (pb - pa) / window)
