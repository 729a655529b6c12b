"""Which clip to ship: the shipping targets (docs/design.md#shipping-verdict) checked on a
transition's metrics.

Pure functions on ``ClipMetrics`` (``pipeline.quality.metrics``): ``physics`` is the clip as
exported (after its end treatment), ``crossfade`` the crossfade of the same length,
``unblended`` the simulated motion before any end treatment. The targets (every one must hold
to ship physics):

- foot sliding <= 1/3 of the crossfade's, or <= ``SLIDE_FLOOR`` where the crossfade itself
  hardly slides;
- ground penetration <= ``PENETRATION_MAX`` (5 mm);
- velocity jump into the target <= the crossfade's, or <= ``SEAM_FLOOR`` (0.2 m/s);
- end-pose error at the last frame 0 (``END_POSE_TOL``);
- the end treatment adds at most 20 % to the unblended motion's foot sliding and jerk;
- a real motion: a clip of one frame (the best trajectory cut at its first frame) is a hard
  cut, never shippable as a transition;
- no fall: a simulated clip that falls before the cut (``pipeline.motion.falls``) is never
  shipped as physics.

Verdict: ``physics better`` when every target holds; ``crossfade better`` when the physics
clip falls, is a hard cut, or is no better than the crossfade on any of foot sliding,
penetration and the jump into the target; ``mixed`` otherwise. Jerk is not compared with the
crossfade: a linear blend of two smooth clips has almost none, whatever it looks like.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

SLIDE_FLOOR = 0.02  # m/s
PENETRATION_MAX = 0.005  # m
SEAM_FLOOR = 0.2  # m/s
END_POSE_TOL = 1e-6  # m
ADDED_MAX = 1.2  # end treatment / unblended, sliding and jerk

PHYSICS_BETTER, CROSSFADE_BETTER, MIXED = "physics better", "crossfade better", "mixed"
SEVERITY = {CROSSFADE_BETTER: 0, MIXED: 1, PHYSICS_BETTER: 2}  # worst first


@dataclass(frozen=True)
class Check:
    """One target: its name, the value measured, the limit it must not pass, and whether it
    holds (NaN values, e.g. no grounded foot, count as holding)."""

    name: str
    value: float
    limit: float
    ok: bool


def _check(name: str, value: float, limit: float) -> Check:
    ok = not (math.isfinite(value) and math.isfinite(limit)) or value <= limit
    return Check(name, float(value), float(limit), bool(ok))


def ratio(a: float, b: float) -> float:
    """a / b; NaN when either is NaN or b is 0."""
    if not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return math.nan
    return a / b


def checks(physics, crossfade, unblended=None, *, n_frames: int | None = None,
           fell: bool | None = None) -> list[Check]:
    """Every shipping target (docs/design.md#shipping-verdict) on the metrics of the exported
    physics clip (``n_frames``: its length in frames, when known: 1 is a hard cut; ``fell``:
    whether the simulated clip falls, when known)."""
    out = [
        _check("foot sliding", physics.foot_sliding,
               max(crossfade.foot_sliding / 3.0, SLIDE_FLOOR)
               if math.isfinite(crossfade.foot_sliding) else SLIDE_FLOOR),
        _check("ground penetration", physics.ground_penetration, PENETRATION_MAX),
        _check("jump into target", physics.seam_out, max(crossfade.seam_out, SEAM_FLOOR)),
        _check("end-pose error", physics.end_pose_error, END_POSE_TOL),
    ]
    if unblended is not None:
        out.append(_check("sliding added by the end", physics.foot_sliding,
                          ADDED_MAX * unblended.foot_sliding + 1e-9))
        out.append(_check("jerk added by the end", physics.jerk, ADDED_MAX * unblended.jerk))
    if n_frames is not None:
        out.append(_check("hard cut (frames)", -float(n_frames), -2.0))
    if fell is not None:
        out.append(_check("falls", float(bool(fell)), 0.0))
    return out


def verdict(physics, crossfade, unblended=None, *, n_frames: int | None = None,
            fell: bool | None = None) -> str:
    """``physics better`` / ``crossfade better`` / ``mixed`` (module docstring)."""
    if (n_frames is not None and n_frames < 2) or fell:
        return CROSSFADE_BETTER  # a hard cut or a fall: the crossfade at least blends
    if all(c.ok for c in checks(physics, crossfade, unblended, n_frames=n_frames)):
        return PHYSICS_BETTER
    pairs = [(physics.foot_sliding, crossfade.foot_sliding),
             (physics.ground_penetration, crossfade.ground_penetration),
             (physics.seam_out, crossfade.seam_out)]
    if not any(math.isfinite(a) and math.isfinite(b) and a < b for a, b in pairs):
        return CROSSFADE_BETTER
    return MIXED
