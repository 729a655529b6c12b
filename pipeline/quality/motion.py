"""One transition's three motions, measured: the exported clip, the crossfade, the unblended sim.

``measure_motion`` takes what the export already has (the problem, its rollout and score, and
the exported clip) and builds, at the clip's frame rate:

- ``physics``: the clip as exported (after its end treatment and the clamp to joint limits);
- ``crossfade``: the crossfade of the same frame count (``pipeline.quality.crossfade``), placed
  so that it ends on the exported clip's last frame;
- ``unblended``: the simulated motion before any end treatment (the same frames; the last one,
  less than a frame past the cut, continuing at the cut's velocity; no move onto the goal), so
  what the end treatment adds is the difference between ``physics`` and it;
- ``before`` / ``after``: source frames before the leave time and placed target frames after the
  enter time (the seams' velocities and the report's previews).

Every metric (``pipeline.quality.metrics``) of the three, self-penetration included
(``pipeline.quality.selfcontact``), whether the simulation falls before the cut
(``pipeline.motion.falls``), and the verdict (``pipeline.quality.verdict``) with its checks.
The export and the report call the same function on the same clip, so they agree. Frames are
generalized positions (F, 7 + J); times in s, lengths in m.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from pipeline.quality.crossfade import Placement, crossfade_frames, heading, sample_clamped
from pipeline.quality.kinematics import ClipKinematics
from pipeline.quality.metrics import ClipMetrics, clip_metrics
from pipeline.quality.verdict import Check, checks, verdict

CONTEXT_S = 0.5  # source tail and target head kept around the clip (s)


@dataclass
class Motion:
    """The measured motions of one transition at ``fps`` Hz (module docstring).

    kin: per clip ("physics", "crossfade"); metrics: also "unblended"; end: the end treatment;
    heading: the start heading (rad); t_max: the cut time (s); fall: why the simulation falls
    before the cut, "" if it does not; self_pairs: per clip the two bodies of its deepest
    self-overlap (("", "") for none).
    """

    rig: object
    spec: object
    fps: float
    physics: np.ndarray
    crossfade: np.ndarray
    unblended: np.ndarray
    before: np.ndarray
    after: np.ndarray
    heading: float
    t_max: float
    end: str = ""
    kin: dict[str, ClipKinematics] = field(default_factory=dict)
    metrics: dict[str, ClipMetrics] = field(default_factory=dict)
    fall: str = ""
    self_pairs: dict[str, tuple[str, str]] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return (len(self.physics) - 1) / self.fps

    @property
    def checks(self) -> list[Check]:
        """Every shipping target on this transition's metrics (``pipeline.quality.verdict``)."""
        m = self.metrics
        return checks(m["physics"], m["crossfade"], m.get("unblended"),
                      n_frames=len(self.physics), fell=bool(self.fall))

    @property
    def verdict(self) -> str:
        m = self.metrics
        return verdict(m["physics"], m["crossfade"], m.get("unblended"),
                       n_frames=len(self.physics), fell=bool(self.fall))


def state_clips(spec):
    """The (source, target) clips of a transition spec, on its rig."""
    from pipeline.clips import state_clip

    return state_clip(spec.source, spec.rig), state_clip(spec.target, spec.rig)


def measure_motion(problem, rollout, result, clip, *, end: str,
                   context_s: float = CONTEXT_S) -> Motion:
    """Measure the exported ``clip`` (a ``Clip``) of ``problem``'s ``rollout`` scored ``result``.

    end: the end treatment the clip was made with; context_s: source tail / target head (s).
    """
    from pipeline.clipend.frames import sim_frames, simulated_frames
    from pipeline.clipend.leg_ik import solver_for
    from pipeline.clips import Clip
    from pipeline.motion.falls import rollout_fall

    spec, fps = problem.spec, clip.fps
    i_max = result.i_max if result.ok else 0
    sim = Clip("sim", spec.rig, 1.0 / problem.frame_dt, rollout.qpos[: i_max + 1])
    unblended = sim_frames(solver_for(spec.rig).model, sim, simulated_frames(sim, fps)[0])[0]
    src, tgt = state_clips(spec)
    # the physics clip ends on the target's first frame where it anchored it (clipend.clip);
    # the crossfade and the target's continuation are placed the same way, so all share one end
    goal_q = np.asarray(clip.qpos[-1])
    place = Placement.between(tgt.sample(spec.target.at), goal_q)
    cross = crossfade_frames(src, spec.source.at, tgt, spec.target.at, place, clip.n_frames, fps)
    before, after = context_frames(src, spec.source.at, tgt, spec.target.at, place, fps,
                                   context_s)
    m = Motion(problem.rig, spec, fps, np.asarray(clip.qpos), cross, unblended, before, after,
               heading(problem.start.qpos), float(result.t_max if result.ok else 0.0), end=end)
    fall = rollout_fall(problem, rollout, i_max)
    m.fall = fall.reason if fall.fell else ""
    measure_all(m, goal_q, src.sample(spec.source.at), place.apply(tgt.sample(spec.target.at)))
    return m


def context_frames(src, leave: float, tgt, enter: float, place: Placement, fps: float,
                   context_s: float = CONTEXT_S) -> tuple[np.ndarray, np.ndarray]:
    """(C, 7 + J) source frames before ``leave`` and placed target frames after ``enter``."""
    c = max(2, int(round(context_s * fps)))
    before = np.array([sample_clamped(src, leave - k / fps) for k in range(c, 0, -1)])
    after = place.apply(np.array([sample_clamped(tgt, enter + k / fps)
                                  for k in range(1, c + 1)]))
    return before, after


def measure_all(m: Motion, goal_q: np.ndarray, src_q: np.ndarray, tgt_q: np.ndarray) -> None:
    """Fill ``m.kin``, ``m.metrics`` and ``m.self_pairs`` for the three motions."""
    from pipeline.quality.selfcontact import self_contact

    seams = ClipKinematics.of(m.rig, np.array([m.before[-1], src_q, tgt_q, m.after[0],
                                               goal_q])).body_pos
    before, after, goal = seams[0:2], seams[2:4], seams[4]
    for name, frames in (("physics", m.physics), ("crossfade", m.crossfade),
                         ("unblended", m.unblended)):
        kin = ClipKinematics.of(m.rig, frames)
        contact = self_contact(m.rig, frames)
        if name != "unblended":
            m.kin[name] = kin
        m.metrics[name] = measure(kin, m.fps, goal, before, after, contact.depth)
        m.self_pairs[name] = contact.worst_pair
    m.metrics["unblended"] = dataclasses.replace(m.metrics["unblended"], seam_out=float("nan"))


def measure(kin: ClipKinematics, fps: float, goal: np.ndarray, before: np.ndarray,
            after: np.ndarray, self_depth: np.ndarray | None = None) -> ClipMetrics:
    """The metrics of a motion's kinematics; end-pose error at its last frame; self_depth (F,)
    each frame's deepest self-overlap (m), None when not measured."""
    return clip_metrics(body_pos=kin.body_pos, foot_points=kin.foot_points,
                        lowest_z=kin.lowest_z, fps=fps, end_body_pos=kin.body_pos[-1],
                        goal_body_pos=goal, before=before, after=after, self_depth=self_depth)
