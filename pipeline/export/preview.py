"""Stitched preview clips (source tail + transition + target head) and export clamping.

The preview shows a transition in context for review: up to ``CONTEXT_S`` seconds of the source
clip before the leave time, the transition itself (which starts on the source state and ends
exactly on the goal pose), then up to ``CONTEXT_S`` seconds of the target clip after the enter
time, moved and turned by the transition's goal transform so it continues where the
transition ends. All three parts are sampled at the transition clip's frame rate.
"""

from __future__ import annotations

import numpy as np

from pipeline.clips import Clip, state_clip
from pipeline.clips.state import place, placement_onto
from pipeline.rig import load_rig

CONTEXT_S = 1.0


def clamp_to_limits(clip: Clip) -> tuple[Clip, dict[str, float]]:
    """The clip with hinge angles clamped to the rig's limits, and the largest overshoot per
    clamped joint (degrees). MuJoCo's limits are soft, so a simulated pose may pass a limit
    by a fraction of a degree; exported files stay inside the limits the importer enforces."""
    rig = load_rig(clip.rig)
    lo, hi = rig.joint_range[:, 0], rig.joint_range[:, 1]
    q = clip.qpos.copy()
    over = np.maximum(q[:, 7:] - hi, 0) + np.maximum(lo - q[:, 7:], 0)
    q[:, 7:] = np.clip(q[:, 7:], lo, hi)
    report = {rig.joint_names[j]: float(f"{np.degrees(over[:, j].max()):.3g}")
              for j in range(rig.n_joints) if over[:, j].max() > 1e-9}
    return Clip(clip.name, clip.rig, clip.fps, q, clip.source, dict(clip.notes)), report


def _clip_of(state, rig: str) -> Clip:
    return state_clip(state, rig)


def _place(frames: np.ndarray, raw: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Target-clip frames (F, 7 + J) moved like ``raw`` (its frame at the enter time) was moved
    onto ``goal``: a turn about Z through raw's root, then the horizontal shift to goal's."""
    return place(frames, *placement_onto(raw, goal))


def preview_clip(problem, transition: Clip, *, context: float = CONTEXT_S
                 ) -> tuple[Clip, dict[str, float]]:
    """The stitched preview and its segment lengths (s): source_tail, transition, target_head."""
    spec, fps, rig = problem.spec, transition.fps, transition.rig
    source, target = _clip_of(spec.source, rig), _clip_of(spec.target, rig)
    n_tail = int(np.floor(min(context, spec.source.at) * fps + 1e-9))
    tail = np.array([source.sample(spec.source.at - k / fps) for k in range(n_tail, 0, -1)])
    n_head = int(np.floor(min(context, target.duration - spec.target.at) * fps + 1e-9))
    head = np.array([target.sample(spec.target.at + k / fps) for k in range(1, n_head + 1)])
    if n_head:
        # the transition ends on the target's first frame as the transition anchored it
        head = _place(head, target.sample(spec.target.at), transition.qpos[-1])
    parts = [p for p in (tail, transition.qpos, head) if len(p)]
    qpos = np.concatenate(parts)
    qpos[:, 3:7] = _continuous(qpos[:, 3:7])
    segments = {"source_tail_s": n_tail / fps, "transition_s": transition.duration,
                "target_head_s": n_head / fps}
    notes = {"preview": segments}
    return Clip(f"{transition.name}-preview", rig, fps, qpos, "preview", notes), segments


def _continuous(quats: np.ndarray) -> np.ndarray:
    """Quaternions with signs flipped so consecutive ones lie in one hemisphere."""
    out = quats.copy()
    for i in range(1, len(out)):
        if np.dot(out[i], out[i - 1]) < 0:
            out[i] = -out[i]
    return out
