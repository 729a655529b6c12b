"""Two-bone leg IK on the rig's own segments: keep a planted foot where it is.

A leg is the chain thigh (three hip hinges) -> shin (knee hinge) -> foot (ankle hinge) of each
``rig.feet`` bone, with the segment lengths of the rig's MJCF (hip -> knee ``l1``, knee ->
ankle ``l2``, m). ``solve_leg`` moves one leg of a pose (qpos (7 + J,)) so that the foot body's
origin (the ankle) lands on a target point (world, m) and the foot points along a target
direction as far as its one ankle hinge allows:

1. knee: the law of cosines for the hip-ankle distance. The distance is clamped to
   ``MAX_REACH`` of the straight leg, so the knee keeps a small bend (about 5 degrees on
   humanoid30) and the IK never stretches or extrapolates a straight leg: an ankle target
   beyond reach is missed (the foot lifts), never reached by a leg longer than the rig's;
2. hip: damped Gauss-Newton on the three hip hinges, each step taken only where it lowers the
   residual (backtracking): the ankle's position, and with a target direction also the foot's
   heading about the vertical (the swing of the knee about the hip-ankle line is the hip's
   third degree of freedom, so a planted foot does not twist);
3. ankle: the one hinge turned to bring the foot's forward axis onto the target direction.

Every angle stays inside the rig's joint limits (steps are clipped to them), so a target the
limits forbid is missed rather than reached by an impossible pose. Angles in radians.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

MAX_REACH = 0.999  # fraction of the straight leg's length the IK may reach
HIP_ITERATIONS = 12
TOLERANCE = 1e-6  # m, ankle position error at which the hip iteration stops
DAMPING = 1e-3  # m, of the damped least-squares hip step
YAW_WEIGHT = 0.1  # m per rad: the foot's heading error against the ankle's position error
BACKTRACKS = 6  # halvings of a hip step that does not lower the residual


@dataclass(frozen=True, eq=False)
class Leg:
    """One leg: MuJoCo body ids, qpos addresses (hip: 3, knee, ankle), joint ids, limits (rad)
    and segment lengths l1 (hip -> knee), l2 (knee -> ankle) in m."""

    foot: int
    hip_q: np.ndarray
    knee_q: int
    ankle_q: int
    hip_jnt: np.ndarray
    ankle_jnt: int
    hip_range: np.ndarray  # (3, 2)
    knee_range: np.ndarray  # (2,)
    ankle_range: np.ndarray  # (2,)
    l1: float
    l2: float
    foot_geoms: tuple[int, ...]


def _joint_ids(model, rig, bone) -> list[int]:
    return [model.joint(j).id for j in rig.bone(bone).joints]


def legs_of(rig, model) -> tuple[Leg, ...]:
    """The legs of ``rig`` (one per ``rig.feet`` bone, in that order) on ``model``."""
    legs = []
    for foot in rig.feet:
        shin = rig.bone(foot).parent
        thigh = rig.bone(shin).parent
        hip, knee, ankle = (_joint_ids(model, rig, b) for b in (thigh, shin, foot))
        if len(hip) != 3 or len(knee) != 1 or len(ankle) != 1:
            raise ValueError(f"leg of {foot}: expected 3 hip, 1 knee and 1 ankle hinge")
        off_knee = np.asarray(model.body(rig.bone(shin).body).pos, float)
        off_ankle = np.asarray(model.body(rig.bone(foot).body).pos, float)
        if np.linalg.norm(np.cross(off_knee, off_ankle)) > 1e-6 * np.linalg.norm(off_knee):
            raise ValueError(f"leg of {foot}: the rest leg must be straight for two-bone IK")
        fid = model.body(rig.bone(foot).body).id
        legs.append(Leg(
            foot=fid, hip_q=model.jnt_qposadr[hip].copy(), knee_q=int(model.jnt_qposadr[knee[0]]),
            ankle_q=int(model.jnt_qposadr[ankle[0]]), hip_jnt=np.array(hip), ankle_jnt=ankle[0],
            hip_range=model.jnt_range[hip].copy(), knee_range=model.jnt_range[knee[0]].copy(),
            ankle_range=model.jnt_range[ankle[0]].copy(), l1=float(np.linalg.norm(off_knee)),
            l2=float(np.linalg.norm(off_ankle)),
            foot_geoms=tuple(g for g in range(model.ngeom) if model.geom_bodyid[g] == fid)))
    return tuple(legs)


def knee_angle(dist: float, l1: float, l2: float, lo: float, hi: float, *,
               reach: float = MAX_REACH) -> float:
    """Knee flex (rad, 0 = straight) that puts hip and ankle ``dist`` (m) apart.

    The distance is clamped to [|l1 - l2|, reach (l1 + l2)] (reach <= 1: never longer than
    the straight leg), the angle to the knee's limits [lo, hi].
    """
    reach = min(float(reach), 1.0)
    d = float(np.clip(dist, abs(l1 - l2) + 1e-9, reach * (l1 + l2)))
    cos_inner = (l1 * l1 + l2 * l2 - d * d) / (2.0 * l1 * l2)
    return float(np.clip(np.pi - np.arccos(np.clip(cos_inner, -1.0, 1.0)), lo, hi))


class LegSolver:
    """IK for the legs of one rig (a reusable MjData on the rig's base model)."""

    def __init__(self, rig):
        self.model = rig.base_model()
        self.data = mujoco.MjData(self.model)
        self.legs = legs_of(rig, self.model)
        self.bones = np.array([self.model.body(b.body).id for b in rig.bones])
        self._body_geoms = [g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] != 0]

    def pose(self, qpos: np.ndarray) -> None:
        """Forward kinematics of ``qpos`` into the solver's data."""
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)

    def foot_frame(self, qpos: np.ndarray, leg: Leg) -> tuple[np.ndarray, np.ndarray]:
        """The foot's world origin (3,) and rotation matrix (3, 3) in pose ``qpos``."""
        self.pose(qpos)
        return self.data.xpos[leg.foot].copy(), self.data.xmat[leg.foot].reshape(3, 3).copy()

    def solve(self, qpos: np.ndarray, leg: Leg, target: np.ndarray,
              forward: np.ndarray | None = None) -> np.ndarray:
        """A copy of ``qpos`` with ``leg`` moved to put the ankle on ``target`` (3,) and the
        foot's forward (+X) axis as close to ``forward`` (3,) as the ankle hinge allows."""
        q = np.array(qpos, dtype=float)
        d = self.data
        self.pose(q)
        hip = d.xanchor[leg.hip_jnt[0]].copy()
        # a pose whose own leg is straighter than MAX_REACH may keep it, never go past it
        reach = max(MAX_REACH, np.linalg.norm(d.xpos[leg.foot] - hip) / (leg.l1 + leg.l2))
        q[leg.knee_q] = knee_angle(np.linalg.norm(target - hip), leg.l1, leg.l2,
                                   *leg.knee_range, reach=reach)
        self._solve_hip(q, leg, target, forward)
        if forward is not None:
            self.pose(q)
            a = d.xaxis[leg.ankle_jnt]
            f = d.xmat[leg.foot].reshape(3, 3)[:, 0]
            turn = np.arctan2(a @ np.cross(f, forward), f @ forward - (a @ f) * (a @ forward))
            q[leg.ankle_q] = np.clip(q[leg.ankle_q] + turn, *leg.ankle_range)
        return q

    def _solve_hip(self, q: np.ndarray, leg: Leg, target: np.ndarray,
                   forward: np.ndarray | None) -> None:
        """The hip angles of ``q`` (in place) by damped Gauss-Newton with a backtracking line
        search: a step (clipped to the joint limits) is taken only where it lowers the
        residual, halved up to ``BACKTRACKS`` times, so the hip never leaves the branch of the
        pose it starts from (a full step from a far target, clipped at a limit, swung a held
        foot 0.8 m forward and up for one frame on RobotExpressive Walking -> stand)."""
        lo, hi = leg.hip_range[:, 0], leg.hip_range[:, 1]
        self.pose(q)
        res, jac = self._hip_residual(leg, target, forward)
        for _ in range(HIP_ITERATIONS):
            if np.abs(res).max() < TOLERANCE:
                break
            step = np.linalg.solve(jac.T @ jac + DAMPING ** 2 * np.eye(3), jac.T @ res)
            start, cost = q[leg.hip_q].copy(), float(res @ res)
            for _ in range(BACKTRACKS + 1):
                q[leg.hip_q] = np.clip(start + step, lo, hi)
                self.pose(q)
                new, new_jac = self._hip_residual(leg, target, forward)
                if float(new @ new) < cost:
                    res, jac = new, new_jac
                    break
                step = 0.5 * step
            else:  # no step lowers the residual: the pose it started from stays
                q[leg.hip_q] = start
                self.pose(q)
                break

    def _hip_residual(self, leg: Leg, target: np.ndarray, forward: np.ndarray | None):
        """Residual (3 or 4,) and its Jacobian in the hip angles: the ankle's position error
        (m) and, with ``forward``, the foot's heading error about Z (rad, x YAW_WEIGHT m)."""
        d = self.data
        ankle = d.xpos[leg.foot]
        axes = d.xaxis[list(leg.hip_jnt)]  # (3, 3): one hip axis per row
        # (3, 3) d ankle / d hip angle, one column per hip hinge; C order, so the solve's
        # products sum in the order they always did (the same bits)
        jac = np.ascontiguousarray(cross_rows(axes, ankle - d.xanchor[list(leg.hip_jnt)]).T)
        res = target - ankle
        if forward is None:
            return res, jac
        f = d.xmat[leg.foot].reshape(3, 3)[:, 0]
        norm = f[0] ** 2 + f[1] ** 2
        if norm < 1e-6 or forward[0] ** 2 + forward[1] ** 2 < 1e-6:
            return res, jac  # a foot pointing straight up or down has no heading
        yaw_err = np.arctan2(forward[1], forward[0]) - np.arctan2(f[1], f[0])
        yaw_err = (yaw_err + np.pi) % (2 * np.pi) - np.pi
        df = cross_rows(axes, f[None])  # (3, 3): d f / d hip angle, one per row
        dyaw = (f[0] * df[:, 1] - f[1] * df[:, 0]) / norm
        return (np.append(res, YAW_WEIGHT * yaw_err),
                np.vstack([jac, YAW_WEIGHT * dyaw[None]]))

    def foot_corners(self, leg: Leg) -> np.ndarray:
        """(P, 3) corners of the foot's box geoms in the foot body's frame (m); other geoms
        the corners of their bounding cube."""
        m = self.model
        out = []
        for g in leg.foot_geoms:
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                gq = np.zeros(9)
                mujoco.mju_quat2Mat(gq, m.geom_quat[g])
                out.append(m.geom_pos[g] + (_SIGNS * m.geom_size[g]) @ gq.reshape(3, 3).T)
            else:
                out.append(m.geom_pos[g] + _SIGNS * m.geom_rbound[g])
        return np.concatenate(out)

    def lowest_foot_point(self, leg: Leg, origin: np.ndarray, rot: np.ndarray) -> float:
        """Lowest world z (m) of the foot's box geoms with the foot body at (origin, rot)."""
        return float((origin + self.foot_corners(leg) @ rot.T)[:, 2].min())

    def lowest_point(self, qpos: np.ndarray) -> float:
        """Lowest world z (m) of the whole body in pose ``qpos`` (box corners; capsule and
        sphere ends minus their radius; other geoms their bounding sphere)."""
        self.pose(qpos)
        m, d = self.model, self.data
        low = np.inf
        for g in self._body_geoms:
            size, centre = m.geom_size[g], d.geom_xpos[g]
            rot = d.geom_xmat[g].reshape(3, 3)
            kind = m.geom_type[g]
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                z = (centre + (_SIGNS * size) @ rot.T)[:, 2].min()
            elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                z = centre[2] - size[0]
            elif kind in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
                z = centre[2] - abs(rot[2, 2]) * size[1] - size[0]
            else:
                z = centre[2] - m.geom_rbound[g]
            low = min(low, float(z))
        return low


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of a (n, 3) and b (n, 3) or (1, 3), with the same products and
    differences as ``np.cross`` (so the same bits), without its axis handling: on the leg IK's
    3-vectors that handling was 70 % of a clip's end treatment."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
                     a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


@functools.lru_cache(maxsize=4)
def solver_for(rig_name: str) -> LegSolver:
    """The cached ``LegSolver`` of a rig (one per process)."""
    from pipeline.rig import load_rig

    return LegSolver(load_rig(rig_name))
