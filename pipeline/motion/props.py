"""A state's own props: obstacles that belong to a state (the chair a sitting clip sits on),
in the scene of every transition that leaves it.

A box of ``[[states.NAME.boxes]]`` is given in the state clip's own frame: where the clip's
pose at the state's ``at`` stands (``docs/manifest.md``). A transition *from* the state starts
exactly there (the simulation's source is the clip's own pose), so its scene is the manifest's
``[environment]`` plus the state's boxes as given; other transitions never see them.

Transitions *into* the state do not get them: the goal pose stands where the goal transform
puts it (the target's root on the source's, plus ``root_offset``), and a seat under a seated
goal placed on a standing source's root would stand where that source's own legs are at the
start (a seated pose's feet are 0.4 m in front of its hips). Such a transition ends on the
seated pose as before, with nothing under it.

``goal_transform`` is the goal transform itself, shared with the problem. Positions in m
(world, Z up), yaw in radians in the transform.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from pipeline.clips.state import heading_of
from pipeline.motion.spec import Box, Environment


def goal_transform(start_qpos: np.ndarray, target_qpos: np.ndarray,
                   root_offset: tuple[float, float], heading: float
                   ) -> tuple[float, np.ndarray, np.ndarray]:
    """Yaw (rad), shift (3,) and pivot (3,) that put the target's root (``target_qpos``,
    (7 + J,)) at the source root (``start_qpos``) plus ``root_offset`` (forward, left; m, in
    the source's heading frame), facing the source heading plus ``heading`` (deg)."""
    h_src, h_tgt = heading_of(start_qpos), heading_of(target_qpos)
    yaw = h_src + np.radians(heading) - h_tgt
    fwd, left = root_offset
    c, s = np.cos(h_src), np.sin(h_src)
    dest = np.asarray(start_qpos[:2], float) + np.array([c * fwd - s * left, s * fwd + c * left])
    pivot = np.array([target_qpos[0], target_qpos[1], 0.0])
    shift = np.array([dest[0] - target_qpos[0], dest[1] - target_qpos[1], 0.0])
    return float(yaw), shift, pivot


def with_source_props(environment: Environment, source_boxes: tuple[Box, ...]) -> Environment:
    """The scene of a transition that leaves a state with ``source_boxes``: ``environment``
    plus those boxes, after its own."""
    if not source_boxes:
        return environment
    return replace(environment, boxes=environment.boxes + tuple(source_boxes))
