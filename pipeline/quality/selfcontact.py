"""Self-collision of a clip: how deep body parts that are not joined pass into each other.

The rig's bodies do not collide with each other in the simulation (every limb geom has
``contype`` 2 and ``conaffinity`` 1, so only the ground and obstacles touch them). This module
only *measures*: on a copy of the rig's base model every body geom (and body) is given one
collision bit (``contype`` = ``conaffinity`` = 4) and the ground none, so ``mj_collision`` reports
exactly the pairs of body geoms that overlap. MuJoCo leaves out geoms of the same body and of a
parent and its child (``filterparent``, on by default), so what remains is interpenetration
between non-adjacent body parts: a hand inside the hips, one knee inside the other. The margin
is 0: only geoms that really overlap give a contact, its ``dist`` the (negative) depth.

Nothing here changes the simulation; positions in m, world frame.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

SELF_BIT = 4  # a collision bit no geom of the rig uses


@dataclass(frozen=True)
class SelfContact:
    """depth (F,): per frame the deepest overlap (m, >= 0) between non-adjacent bodies;
    worst_pair: the two body names of the deepest overlap over all frames (("", "") if none)."""

    depth: np.ndarray
    worst_pair: tuple[str, str]

    @property
    def worst(self) -> float:
        """The deepest overlap over the clip (m); NaN for a clip with no frames."""
        return float(self.depth.max()) if self.depth.size else float("nan")


def self_contact_model(model):
    """A copy of ``model`` in which only body geoms collide, each with every other one."""
    m = copy.copy(model)
    body = m.geom_bodyid != 0
    m.geom_contype[:] = np.where(body, SELF_BIT, 0)
    m.geom_conaffinity[:] = np.where(body, SELF_BIT, 0)
    m.geom_margin[:] = 0.0
    m.geom_gap[:] = 0.0
    bodies = np.arange(m.nbody) != 0  # MuJoCo's broadphase reads the per-body masks too
    m.body_contype[:] = np.where(bodies, SELF_BIT, 0)
    m.body_conaffinity[:] = np.where(bodies, SELF_BIT, 0)
    return m


def self_contact(rig, qpos: np.ndarray) -> SelfContact:
    """The self-collision of frames ``qpos`` (F, 7 + J) of ``rig`` (a ``pipeline.rig`` rig)."""
    import mujoco

    model = self_contact_model(rig.base_model())
    data = mujoco.MjData(model)
    frames = np.atleast_2d(np.asarray(qpos, float))
    depth = np.zeros(len(frames))
    worst, pair = 0.0, (-1, -1)
    for k, q in enumerate(frames):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        if data.ncon == 0:
            continue
        dist = data.contact.dist[: data.ncon]
        i = int(np.argmin(dist))
        depth[k] = max(0.0, -float(dist[i]))
        if depth[k] > worst:
            worst, pair = depth[k], tuple(int(g) for g in data.contact.geom[i])
    names = tuple(model.body(int(model.geom_bodyid[g])).name for g in pair) if worst > 0 \
        else ("", "")
    return SelfContact(depth, names)
