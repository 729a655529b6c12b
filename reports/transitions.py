"""Per transition: pick its best run, rebuild the best clip and the crossfade, measure both.

The best run of a transition is the one the export chose when ``clips/<transition>/*.json``
names a ``run_id``; otherwise the ok run with the highest ``best_fitness`` (over every schedule
step and sampler, as the export does). The best clip is rebuilt from ``best/<run_id>.npy`` and
the run's ``spec_json`` exactly as the export builds it: ``clip_of_rollout`` with the end
treatment of the run's manifest (``[export] end``: "planted" by default, the thesis's linear
blend in the thesis manifests). The crossfade (``reports.crossfade``) has the same frame count.

Three motions are measured ("metrics"): the clip as exported ("physics"), the crossfade, and
the simulated motion before any end treatment ("unblended": the same frames, the last one,
less than a frame past the cut, continuing at the cut's velocity; no move onto the goal), so
what the end treatment adds (sliding, penetration, jerk) is the difference between the first
and the last. End-pose error is measured at the last frame of each (0 by construction for the
exported clip and the crossfade; the unblended motion's is how far the physics got); the
unblended motion has no "clip -> target" seam (its end is not the goal pose).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from reports.crossfade import Placement, crossfade_frames, heading, sample_clamped
from reports.kinematics import ClipKinematics
from reports.metrics import ClipMetrics, clip_metrics

FPS = 30.0
CONTEXT_S = 0.5  # source tail and target head shown around the clip in the preview


def best_runs(runs: pd.DataFrame, exports: dict[str, list[str]], root: Path
              ) -> dict[str, dict | None]:
    """transition -> its best run's row as a dict (None without an ok run), manifest order."""
    out: dict[str, dict | None] = {}
    ok = runs[(runs["status"] == "ok") & (runs["best_path"] != "")]
    for transition in dict.fromkeys(runs["transition"].astype(str)):
        g = ok[ok["transition"] == transition]
        if g.empty:
            out[transition] = None
            continue
        chosen = _exported_run_id(root / "clips" / transition, exports.get(transition, []))
        pick = g[g["run_id"] == chosen] if chosen else g.iloc[0:0]
        if pick.empty:
            pick = g.sort_values(["best_fitness", "run_order"], ascending=[False, True])
        out[transition] = pick.iloc[0].to_dict()
    return out


def no_transition_reason(runs: pd.DataFrame, transition: str) -> str:
    """Why ``transition`` has no clip when its runs ran but found no transition: the reason of
    its best ``no_transition`` run ("" when it has none; ``pipeline.motion.run_status``)."""
    from pipeline.export.run import best_no_transition

    row = best_no_transition(runs[runs["transition"] == transition])
    return str(row["reason"]) if row else ""


def _exported_run_id(folder: Path, files: list[str]) -> str:
    for name in files:
        if name.endswith(".json"):
            try:
                meta = json.loads((folder / name).read_text())
            except (OSError, ValueError):
                continue
            if isinstance(meta, dict) and isinstance(meta.get("run_id"), str):
                return meta["run_id"]
    return ""


@dataclass
class Motion:
    """The rebuilt motions of a transition's best run, at ``fps`` Hz.

    physics, crossfade: (F, 7 + J) frames of the two clips (same F). before, after: (C, 7 + J)
    source frames before the leave time and (placed) target frames after the enter time.
    kin: per clip ("physics", "crossfade"); metrics: also "unblended" (the simulated motion
    before the end treatment); end: the end treatment used; heading: the start heading (rad).
    fall: why the simulation falls before the cut (``pipeline.motion.falls``), "" if it does not.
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
    fall: str = ""  # why the simulated clip falls (pipeline.motion.falls), "" if it does not

    @property
    def duration(self) -> float:
        return (len(self.physics) - 1) / self.fps


def build_motion(root: Path, row: dict, *, fps: float = FPS, context_s: float = CONTEXT_S,
                 end: str | None = None) -> Motion:
    """Rebuild the best clip of ``row`` and its crossfade, with every metric of both.

    end: the end treatment (None: the run directory's manifest's, as the export uses)."""
    from pipeline.clips import Clip, load_clip
    from pipeline.export.preview import clamp_to_limits
    from pipeline.export.run import export_end
    from pipeline.jobs import spec_from_json
    from pipeline.motion import build_problem
    from pipeline.clipend.clip import clip_of_rollout
    from pipeline.clipend.frames import sim_frames, simulated_frames
    from pipeline.clipend.leg_ik import solver_for

    spec = spec_from_json(row["spec_json"])
    problem = build_problem(spec)
    x = np.load(root / row["best_path"], allow_pickle=False)
    rollout = problem.simulate(np.asarray(x, float)[None])[0]
    result = problem.score(rollout)
    end = end or export_end(root)
    # exactly the exported clip: the same end treatment, clamped to the joint limits
    clip = clamp_to_limits(clip_of_rollout(problem, rollout, result, fps=fps, end=end))[0]
    i_max = result.i_max if result.ok else 0
    sim = Clip("sim", spec.rig, 1.0 / problem.frame_dt, rollout.qpos[: i_max + 1])
    times = simulated_frames(sim, fps)[0]
    # the motion the end treatment starts from (past the cut, under a frame, at its velocity)
    unblended = sim_frames(solver_for(spec.rig).model, sim, times)[0]
    src = load_clip(spec.source.clip, rig=spec.rig, bone_map=dict(spec.source.bone_map) or None)
    tgt = load_clip(spec.target.clip, rig=spec.rig, bone_map=dict(spec.target.bone_map) or None)
    # the physics clip ends on the target's first frame where it anchored it (clipend.clip);
    # the crossfade and the target's continuation are placed the same way, so all share one end
    goal_q = np.asarray(clip.qpos[-1])
    place = Placement.between(tgt.sample(spec.target.at), goal_q)
    n = clip.n_frames
    cross = crossfade_frames(src, spec.source.at, tgt, spec.target.at, place, n, fps)
    c = max(2, int(round(context_s * fps)))
    before = np.array([sample_clamped(src, spec.source.at - k / fps) for k in range(c, 0, -1)])
    after = place.apply(np.array([sample_clamped(tgt, spec.target.at + k / fps)
                                  for k in range(1, c + 1)]))
    from pipeline.motion.falls import rollout_fall

    m = Motion(problem.rig, spec, fps, np.asarray(clip.qpos), cross, unblended, before, after,
               heading(problem.start.qpos), float(result.t_max if result.ok else 0.0), end=end)
    fall = rollout_fall(problem, rollout, result.i_max if result.ok else 0)
    m.fall = fall.reason if fall.fell else ""
    enter = place.apply(tgt.sample(spec.target.at))
    _measure(m, goal_q, src.sample(spec.source.at), enter)
    return m


def _measure(m: Motion, goal_q: np.ndarray, src_q: np.ndarray, tgt_q: np.ndarray) -> None:
    """Fill ``m.kin`` and ``m.metrics`` for the three motions."""
    seams = ClipKinematics.of(m.rig, np.array([m.before[-1], src_q, tgt_q, m.after[0],
                                               goal_q])).body_pos
    before, after, goal = seams[0:2], seams[2:4], seams[4]
    for name, frames in (("physics", m.physics), ("crossfade", m.crossfade),
                         ("unblended", m.unblended)):
        kin = ClipKinematics.of(m.rig, frames)
        if name != "unblended":
            m.kin[name] = kin
        m.metrics[name] = measure(kin, m.fps, goal, before, after)
    m.metrics["unblended"] = dataclasses.replace(m.metrics["unblended"], seam_out=float("nan"))


def measure(kin: ClipKinematics, fps: float, goal: np.ndarray, before: np.ndarray,
            after: np.ndarray) -> ClipMetrics:
    """The metrics of a motion's kinematics; end-pose error at its last frame."""
    return clip_metrics(body_pos=kin.body_pos, foot_points=kin.foot_points,
                        lowest_z=kin.lowest_z, fps=fps, end_body_pos=kin.body_pos[-1],
                        goal_body_pos=goal, before=before, after=after)


def describe_failure(exc: BaseException) -> str:
    """One line for the page when a motion cannot be rebuilt."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"{type(exc).__name__}: {text}"[:300]
