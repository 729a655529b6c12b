"""The clip shipped where the physics clip loses: the inertialized crossfade, as a ``Clip``.

Where a transition's verdict is *crossfade better* or its runs found *no transition*
(``pipeline.quality.record``), the export writes this clip in the physics clip's place
(``clips/<transition>/transition.glb`` etc. and the library's animation of that name), marked
``"shipped": "crossfade"`` in the sidecar and ``graph.json``. It is the inertialized crossfade of
``pipeline.quality.blend``: as long as the physics clip when there is one, ending on the same
placed target frame; ``BLEND_S`` (0.5 s) ending on the problem's goal pose when there is none.
It is clamped to the rig's joint limits and measured like every other clip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.clips import Clip

END_NAME = "crossfade (inertialized)"  # the sidecar's clip.end for a shipped crossfade


@dataclass(frozen=True)
class Fallback:
    """The shipped crossfade (``clip``), the joints its clamp moved (degrees), and the metrics
    of it (``blend``) and of the linear crossfade of the same length (``crossfade``)."""

    clip: Clip
    clamped: dict[str, float]
    blend: object
    crossfade: object


def fallback_clip(problem, name: str, *, fps: float, n_frames: int | None = None,
                  goal_q: np.ndarray | None = None) -> Fallback:
    """The inertialized crossfade for ``problem``'s transition (module docstring).

    n_frames: its frame count (None: ``BLEND_S`` at ``fps``); goal_q (7 + J,): the placed target
    frame it ends on (None: the problem's goal pose).
    """
    from pipeline.export.preview import clamp_to_limits
    from pipeline.quality.blend import BLEND_S, inertialized_crossfade
    from pipeline.quality.crossfade import Placement, crossfade_frames
    from pipeline.quality.motion import state_clips

    spec = problem.spec
    src, tgt = state_clips(spec)
    n = int(n_frames) if n_frames else int(round(BLEND_S * fps)) + 1
    goal_q = np.asarray(problem.goal.state.qpos if goal_q is None else goal_q, float)
    place = Placement.between(tgt.sample(spec.target.at), goal_q)
    model = problem.rig.base_model()
    frames = inertialized_crossfade(model, src, spec.source.at, tgt, spec.target.at, place,
                                    n, fps)
    notes = {"end": END_NAME, "fitness": None}
    clip, clamped = clamp_to_limits(Clip(name, spec.rig, fps, frames, "crossfade", notes))
    linear = crossfade_frames(src, spec.source.at, tgt, spec.target.at, place, n, fps)
    blend_m, cross_m = _measure(problem.rig, src, tgt, spec, place, fps, clip.qpos, linear)
    return Fallback(clip, clamped, blend_m, cross_m)


def _measure(rig, src, tgt, spec, place, fps: float, *clips: np.ndarray) -> list:
    """The metrics of each of ``clips`` (F, 7 + J), seams against the source and the target."""
    from pipeline.quality.kinematics import ClipKinematics
    from pipeline.quality.motion import context_frames, measure
    from pipeline.quality.selfcontact import self_contact

    before, after = context_frames(src, spec.source.at, tgt, spec.target.at, place, fps)
    enter = place.apply(tgt.sample(spec.target.at))
    seams = ClipKinematics.of(rig, np.array([before[-1], src.sample(spec.source.at), enter,
                                             after[0], enter])).body_pos
    return [measure(ClipKinematics.of(rig, q), fps, seams[4], seams[0:2], seams[2:4],
                    self_contact(rig, q).depth) for q in clips]
