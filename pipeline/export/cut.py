"""Which cut ships: the exported clip's cut, searched near the optimizer's (``docs/export.md``,
"The cut").

The sampler scores a trajectory at its best cut i_max (the pose, velocity and root goals there,
the jerk up to it: docs/design.md#goals), but the shipping targets
(``pipeline.quality.verdict``) are measured on the exported clip, after its end treatment has
taken the simulation onto the target's pose, and the fitness does not see them: a cut a few
frames earlier or later, where the simulated body is on the same path, can leave the end
treatment a smaller or slower correction. With ``cut = "search"`` (the default outside the
thesis manifests) the export builds the clip at cuts from ``SEARCH_BEFORE`` s before to
``SEARCH_AFTER`` s after the fitness cut, one export frame apart, nearest first, never before
``min_duration`` nor past the simulated horizon, and ships the first that is physics better;
when none is, the best of them by verdict (physics better > mixed > crossfade better), then by
fewest missed targets, then the nearest. Every candidate is measured with the crossfade of its
own length, so no target is relaxed; the clip is the same simulated trajectory, only cut
elsewhere. When every cut of the window falls (the fall begins before it), the cuts before the
fall's first frame are tried too, latest first: the trajectory up to where it is still
standing can still beat the crossfade. ``cut = "fitness"`` keeps the fitness cut (the thesis's, 8.3).

At every cut the ``planted`` end is built in each of its variants (``end_variants``): into a
target that moves, with and without the arrival on the target's run-in; then each again with a
bound (``WINDUP`` rad) on how far the velocity term swings a joint back before it arrives with
the target's velocity (``pipeline.clipend.inertialize``). Into RobotExpressive's Running the
unbounded back swing over a 0.83 s window threw the idle robot's right foot 1.4 m up and the
leg IK onto another branch for three frames (mean squared jerk 87x the simulation's); bounded,
the velocity term runs over a shorter window, which adds jerk of its own where the swing was
small (stand -> crouch: 1.16x), so the bounded variants come after the unbounded ones. On the
studio graph's 56 best runs (the shipped defaults, re-cut): 34 -> 36 physics better (Idle ->
Running, stand -> Running), no verdict worse.

Measured on the studio graph's best runs (``docs/export.md``): the fitness cut ships 9 of 56
transitions physics better, the search 19.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from pipeline.clipend.options import DEFAULT_CUT, check_cut

SEARCH_BEFORE = 0.3  # s before the fitness cut
SEARCH_AFTER = 0.4  # s after it
WINDUP = 0.1  # rad (m for the root): the bounded variant's velocity-term back swing


@dataclass(frozen=True)
class CutChoice:
    """The clip that ships at the chosen cut: the clip (clamped to the joint limits), what
    the clamp changed, its measured motion (``pipeline.quality.motion.Motion``), the result
    with the chosen cut (i_max, t_max; the fitness stays the optimizer's), and how the cut was
    found: the fitness cut's frame, the mode and how many cuts were tried."""

    clip: object
    clamped: dict
    motion: object
    result: object
    fitness_i_max: int
    mode: str
    tried: int
    arrival: float = 0.0  # s: the arrival on the target's run-in (pipeline.clipend.arrival)
    windup: float | None = None  # rad: the velocity term's bound (None: none)

    def describe(self) -> dict:
        """The cut as JSON for ``transition.json``: frames are the simulation's."""
        return {"mode": self.mode, "i_max": int(self.result.i_max),
                "t_max": float(self.result.t_max), "fitness_i_max": int(self.fitness_i_max),
                "tried": int(self.tried), "arrival_s": float(self.arrival),
                "windup_rad": None if self.windup is None else float(self.windup)}


def candidate_cuts(times: np.ndarray, i_fit: int, first: int, *, frame_s: float,
                   before: float = SEARCH_BEFORE, after: float = SEARCH_AFTER) -> list[int]:
    """Simulation frames to try (the fitness cut ``i_fit`` first, then alternately later and
    earlier, ``frame_s`` s apart) within [t_fit - before, t_fit + after], never before frame
    ``first`` nor past the last of ``times`` (F,) s."""
    times = np.asarray(times, float)
    dt = float(times[1] - times[0]) if len(times) > 1 else frame_s
    step = max(1, int(round(frame_s / dt)))
    later = range(i_fit + step, min(len(times) - 1, i_fit + int(round(after / dt))) + 1, step)
    earlier = range(i_fit - step, max(first, i_fit - int(round(before / dt))) - 1, -step)
    out = [i_fit]
    for k in range(max(len(later), len(earlier))):
        out += [seq[k] for seq in (later, earlier) if k < len(seq)]
    return out


def _rank(motion, offset: int) -> tuple:
    from pipeline.quality.verdict import SEVERITY

    missed = sum(not c.ok for c in motion.checks)
    return (-SEVERITY[motion.verdict], missed, abs(offset))


def choose_cut(problem, rollout, result, *, fps: float, name: str, end: str,
               cut: str = DEFAULT_CUT, at: int | None = None,
               arrival: float = 0.0, windup: float | None = None) -> CutChoice:
    """The clip to ship for a simulated ``rollout`` scored as ``result`` (module docstring);
    ``at``, ``arrival``, ``windup``: a cut frame, an arrival (s) and a velocity-term bound
    (rad) already chosen (an export's, read back by the report), built as they are."""
    from pipeline.clipend.clip import clip_of_rollout
    from pipeline.export.preview import clamp_to_limits
    from pipeline.motion.falls import rollout_fall
    from pipeline.motion.goals import first_cut_frame
    from pipeline.quality.motion import measure_motion
    from pipeline.quality.verdict import PHYSICS_BETTER

    check_cut(cut)

    def build(i: int, a: float = 0.0, w: float | None = None) -> CutChoice:
        r = result if i == result.i_max else dataclasses.replace(
            result, i_max=int(i), t_max=float(rollout.times[i]))
        clip, clamped = clamp_to_limits(clip_of_rollout(problem, rollout, r, fps=fps,
                                                        name=name, end=end, arrival=a,
                                                        windup=w))
        return CutChoice(clip, clamped, measure_motion(problem, rollout, r, clip, end=end), r,
                         result.i_max, cut, 1, a, w)

    if at is not None and result.ok and 0 <= at < len(rollout.times):
        return build(at, arrival, windup)
    if cut == "fitness" or not result.ok:
        return build(result.i_max)
    first = first_cut_frame(rollout.times, problem.spec.min_duration)
    variants = end_variants(problem, end, fps)
    best, best_rank, tried = None, None, []

    def search(cuts) -> bool:
        """Build the clips at ``cuts`` (each in every end variant) until one is physics
        better; keep the best by ``_rank``."""
        nonlocal best, best_rank
        for i in cuts:
            for a, w in variants:
                built = build(i, a, w)
                rank = _rank(built.motion, i - result.i_max)
                if best_rank is None or rank < best_rank:
                    best, best_rank = built, rank
                tried.append(i)
                if best.motion.verdict == PHYSICS_BETTER:
                    return True
        return False

    done = search(candidate_cuts(rollout.times, result.i_max, first, frame_s=1.0 / fps))
    if not done and best.motion.fall:  # every cut falls: the trajectory before its fall
        search(before_fall(rollout.times, rollout_fall(problem, rollout).frame, first,
                           frame_s=1.0 / fps, tried=set(tried)))
    return dataclasses.replace(best, tried=len(tried))


def end_variants(problem, end: str, fps: float) -> tuple[tuple[float, float | None], ...]:
    """The (arrival s, windup rad) variants of the end to build at every cut, in order: for
    the ``planted`` end, each arrival (none, and into a target that moves ``ARRIVAL_TIME``,
    ``pipeline.clipend.arrival``) without, then each with the velocity term's ``WINDUP``
    bound; any other end as it is."""
    from pipeline.clipend import arrival

    if end != "planted":
        return ((0.0, None),)
    arrivals = (0.0, arrival.ARRIVAL_TIME) if arrival.target_moves(problem, fps) else (0.0,)
    return tuple((a, w) for w in (None, WINDUP) for a in arrivals)


def before_fall(times: np.ndarray, fall_frame: int, first: int, *, frame_s: float,
                tried: set[int]) -> list[int]:
    """Simulation frames to try when every searched cut falls: those before the fall's first
    frame ``fall_frame``, latest first, ``frame_s`` s apart, never before frame ``first`` nor
    already ``tried`` (none when the simulation does not fall, ``fall_frame`` < 0)."""
    if fall_frame < 1:
        return []
    dt = float(times[1] - times[0]) if len(times) > 1 else frame_s
    step = max(1, int(round(frame_s / dt)))
    return [i for i in range(fall_frame - 1, first - 1, -step) if i not in tried]
