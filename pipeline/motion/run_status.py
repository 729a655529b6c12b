"""Is a run's best trajectory a transition at all? (``docs/store.md``, the run status)

A run ends with status ``no_transition`` (in ``runs.parquet``, with the reason) when its best
sample is nothing better than the start, precisely when one of these holds:

1. no sample was valid (every one diverged, was invalid or ended before ``min_duration``);
2. the best cuts before ``min_duration`` (only possible for rows recorded without it) or at the
   first frame (i_max = 0: the thesis's method, ``min_duration = 0``, allows that cut);
3. the best fitness is not above the *hard cut*'s: eq. 8.14 with the cut at the first simulated
   frame, i.e. the start state itself scored against the goal (its pose, root and velocity
   errors, the jerk of [source 0.1 s before, start, target 0.1 s after], collisions at the
   start). That fitness does not depend on x (``TransitionProblem.hard_cut``); it is what
   "do nothing, cut to the target" scores, so a best that does not beat it has found no motion
   worth shipping. The comparison allows a relative 1e-9 (the same number computed on arrays
   of another length may differ in its last bits).

Otherwise the status stays ``ok``. The status never changes what the sampler did or saw: the
run's curves, best vector and sampler state are kept either way.
"""

from __future__ import annotations

import math

RUN_OK = "ok"
RUN_FAILED = "failed"
RUN_NO_TRANSITION = "no_transition"
# runs that ran to the end: their curves, best vector and sampler state are stored and a
# resume does not run them again
COMPLETED = (RUN_OK, RUN_NO_TRANSITION)
_TOLERANCE = 1e-9


def judge(best: dict, hard_cut: float, min_duration: float, *,
          sigma_j: float = math.inf) -> tuple[str, str]:
    """(status, reason) of a run from its best sample's parts (``EvalResult.parts()``).

    best: {} or a dict with fitness, status, i_max, t_max (s) and mu_J; hard_cut: the hard
    cut's fitness; min_duration: s; sigma_j: the run's sigma_J (m/s^3), to say so when the
    jerk goal is what kept the best below the hard cut. Returns ("ok", "") or
    ("no_transition", why).
    """
    if not best or best.get("status", "ok") != "ok" or not best.get("fitness", 0.0) > 0.0:
        return RUN_NO_TRANSITION, ("no valid sample: every one diverged, was invalid or ended "
                                   f"before min_duration = {min_duration:g} s")
    f, t, i = float(best["fitness"]), float(best.get("t_max", math.nan)), best.get("i_max", -1)
    if i == 0:
        return RUN_NO_TRANSITION, (f"the best (f = {f:.3g}) cuts at the first frame: a hard cut, "
                                   "not a transition")
    if t < min_duration - 1e-9:
        return RUN_NO_TRANSITION, (f"the best (f = {f:.3g}) cuts at t = {t:.3f} s, before "
                                   f"min_duration = {min_duration:g} s")
    if math.isfinite(hard_cut) and f <= hard_cut * (1.0 + _TOLERANCE):
        return RUN_NO_TRANSITION, (f"the best fitness {f:.3g} (cut at t = {t:.3f} s) is not above "
                                   f"the hard cut's {hard_cut:.3g}" + _jerk_hint(best, sigma_j))
    return RUN_OK, ""


def _jerk_hint(best: dict, sigma_j: float) -> str:
    """A note when the jerk factor alone is below e^-10: footsteps' contact impacts make mu_J
    1e5-1e6 (m/s^3)^2, which sigma_J = 100 (calibrated on stand -> crouch) cannot afford."""
    mu_j = float(best.get("mu_J", math.nan))
    if not (math.isfinite(mu_j) and math.isfinite(sigma_j)) or 0.5 * mu_j / sigma_j ** 2 < 10:
        return ""
    return (f"; the jerk goal dominates (mu_J = {mu_j:.2g} (m/s^3)^2 at sigma_J = {sigma_j:g}): "
            "transitions with footsteps need sigma_J of about 1000 (docs/moving.md)")
