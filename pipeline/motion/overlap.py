"""Obstacles that intersect a pose: the scene's own collision test, run once at validation.

A transition starts in the source clip's pose; an obstacle box or mesh that already cuts
through the character there makes every evaluation start inside a contact (MuJoCo pushes the
bodies apart in the first steps), which is almost never what the manifest meant. The check
places the rig in the pose, runs MuJoCo's collision detection on the same scene the simulation
uses (``scene.build_model``: boxes, and meshes as the convex hulls of their parts) and lists
the obstacles any bone geom penetrates by more than ``TOLERANCE_M``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pipeline.motion.scene import build_model
from pipeline.motion.spec import Environment

TOLERANCE_M = 0.005  # penetration (m) ignored: a foot resting on a box's top face touches it


def pose_overlaps(rig_name: str, environment: Environment, qpos: np.ndarray, *,
                  tolerance: float = TOLERANCE_M) -> list[str]:
    """Key paths (``environment.boxes[0]``, ``environment.meshes[1]``) of the obstacles the
    rig penetrates in the pose ``qpos`` (7 + J,), in the manifest's order, each once."""
    if not environment.boxes and not environment.meshes:
        return []
    model = build_model(rig_name, environment)
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    hit: set[str] = set()
    for c in data.contact[:data.ncon]:
        names = [model.geom(int(g)).name for g in (c.geom1, c.geom2)]
        bodies = [int(model.geom_bodyid[int(g)]) for g in (c.geom1, c.geom2)]
        obstacle = next((n for n, b in zip(names, bodies) if b == 0 and _is_obstacle(n)), None)
        if obstacle is not None and any(b != 0 for b in bodies) and c.dist < -tolerance:
            hit.add(_key_path(obstacle))
    order = [f"environment.boxes[{i}]" for i in range(len(environment.boxes))] + \
        [f"environment.meshes[{i}]" for i in range(len(environment.meshes))]
    return [k for k in order if k in hit]


def _is_obstacle(name: str) -> bool:
    return name.startswith("box") or name.startswith("mesh")


def _key_path(geom_name: str) -> str:
    """``box3`` -> ``environment.boxes[3]``; ``mesh1_4`` (part 4 of mesh 1) ->
    ``environment.meshes[1]`` (the names ``scene.add_obstacles`` gives)."""
    if geom_name.startswith("box"):
        return f"environment.boxes[{int(geom_name[3:])}]"
    return f"environment.meshes[{int(geom_name[4:].split('_')[0])}]"
