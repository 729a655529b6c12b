"""Which clip a transition ships, and the JSON record of why (``transition.json``, ``graph.json``).

The export ships the physics clip unless it loses: a transition whose verdict is *crossfade
better* (the clip falls, is a hard cut, or beats the crossfade on none of foot sliding,
penetration and the jump into the target; ``pipeline.quality.verdict``) or whose runs found
*no transition* ships the inertialized crossfade instead (``pipeline.quality.blend``), so an
engine always has a playable graph. The record (every number in SI units, NaN as null)::

    verdict: "physics better" | "mixed" | "crossfade better" | "no transition"
    shipped: "physics" | "crossfade"
    falls: why the simulated clip falls before the cut, or null
    metrics: {unblended, exported, crossfade, [blend]}: each {foot_sliding, ground_penetration,
             self_penetration, end_pose_error, seam_in, seam_out, jerk}
             (exported: the physics clip as exported; blend: the inertialized crossfade, when
             it is shipped)
    self_penetration_bodies: {clip: [body, body]}: the deepest self-overlap's two bodies
    checks: [{name, value, limit, ok}]   every shipping target on the exported physics clip

A transition with no transition has no physics metrics and no checks, only ``crossfade`` and
``blend``.
"""

from __future__ import annotations

import math

from pipeline.quality.verdict import CROSSFADE_BETTER, MIXED, PHYSICS_BETTER

NO_TRANSITION = "no transition"
VERDICTS = (PHYSICS_BETTER, MIXED, CROSSFADE_BETTER, NO_TRANSITION)
SHIPPED_PHYSICS, SHIPPED_CROSSFADE = "physics", "crossfade"
CLIP_KEYS = {"unblended": "unblended", "physics": "exported", "crossfade": "crossfade"}


def shipped_for(verdict: str) -> str:
    """``physics`` for a verdict the physics clip wins or shares, else ``crossfade``."""
    return SHIPPED_PHYSICS if verdict in (PHYSICS_BETTER, MIXED) else SHIPPED_CROSSFADE


def _num(v) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def metrics_json(metrics) -> dict:
    """A ``ClipMetrics`` as JSON-safe numbers (NaN -> null)."""
    return {k: _num(v) for k, v in metrics.as_dict().items()}


def quality_record(motion, *, blend=None) -> dict:
    """The record of a transition with a physics clip (``motion``: a measured
    ``pipeline.quality.motion.Motion``; ``blend``: the shipped crossfade's ``ClipMetrics``, when
    the physics clip loses)."""
    verdict = motion.verdict
    metrics = {CLIP_KEYS[k]: metrics_json(v) for k, v in motion.metrics.items()}
    pairs = {CLIP_KEYS[k]: list(v) for k, v in motion.self_pairs.items() if any(v)}
    if blend is not None:
        metrics["blend"] = metrics_json(blend)
    return {"verdict": verdict, "shipped": shipped_for(verdict), "falls": motion.fall or None,
            "metrics": metrics, "self_penetration_bodies": pairs,
            "checks": [{"name": c.name, "value": _num(c.value), "limit": _num(c.limit),
                        "ok": c.ok} for c in motion.checks]}


def no_transition_record(crossfade, blend) -> dict:
    """The record of a transition whose runs found no transition (``ClipMetrics`` of the
    linear crossfade and of the shipped inertialized one)."""
    return {"verdict": NO_TRANSITION, "shipped": SHIPPED_CROSSFADE, "falls": None,
            "metrics": {"crossfade": metrics_json(crossfade), "blend": metrics_json(blend)},
            "self_penetration_bodies": {}, "checks": []}
