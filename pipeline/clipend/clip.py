"""The exported transition clip (thesis 8.3; ``docs/export.md``).

The cut trajectory (simulated frames up to i_max) resampled at the export frame rate, its end
treated so the clip ends exactly on the target clip's frame at its enter time (``end``,
``options.END_TREATMENTS``):

- ``"planted"`` (default, ``planted``): ``"inertialize"`` onto the goal pose placed on the foot
  the simulation planted (``placement``), the feet held, the root's ground velocity
  inertialized too, so the clip enters the target at the target's speed, then lifted above
  the ground (``ground``);
- ``"inertialize"`` (``inertialize``): the remaining offset decays with continuous velocity
  and grounded feet stay on the ground, at the "achieved" anchor, the root's ground velocity
  the simulation's;
- ``"linear"`` (``linear``): the thesis's: the last ``linear.BLEND_TIME`` seconds blended
  linearly into the goal pose (kept for the thesis manifests and for comparison).

Where that last frame stands (``anchor``, ``options.ANCHORS``; with ``"achieved"``, the
``"planted"`` end moves it further, onto the simulation's planted foot):

- ``"achieved"`` (default): the target's pose and heading as the goal transform places them,
  but at the ground position (x, y) the simulated character actually reached at the cut. The
  target clip then continues from where the character is, as an engine playing it with root
  motion does. The root goal's residual (mu_R) is not dragged away in the blend: dragging a
  body 0.2 m in 0.2 s is 1 m/s of foot sliding, more than any crossfade.
- ``"goal"``: exactly the goal placement, residual and all (the thesis's literal reading).
"""

from __future__ import annotations

import numpy as np

from pipeline.clips.clip import Clip
from pipeline.clipend.frames import simulated_frames
from pipeline.clipend.inertialize import inertialize
from pipeline.clipend.linear import linear_end
from pipeline.clipend.options import DEFAULT_END, check_anchor, check_end
from pipeline.clipend.planted import planted_end_frames


def end_pose(problem, cut_qpos: np.ndarray, anchor: str = "achieved") -> np.ndarray:
    """The clip's last frame (7 + J,): the goal pose, anchored as ``anchor`` says."""
    check_anchor(anchor)
    goal = problem.goal.state.qpos.copy()
    if anchor == "achieved":
        goal[:2] = cut_qpos[:2]
    return goal


def transition_clip(problem, x: np.ndarray, *, fps: float = 30.0, name: str = "transition",
                    anchor: str = "achieved", end: str = DEFAULT_END) -> Clip:
    """The transition clip for parameters x: frames at ``fps`` Hz from the leave time (t = 0)
    to the cut (t_max, rounded up to a whole frame), ending exactly on the goal pose."""
    rollout = problem.simulate(np.asarray(x, dtype=float)[None])[0]
    return clip_of_rollout(problem, rollout, problem.score(rollout), fps=fps, name=name,
                           anchor=anchor, end=end)


def clip_of_rollout(problem, rollout, result, *, fps: float = 30.0, name: str = "transition",
                    anchor: str = "achieved", end: str = DEFAULT_END,
                    arrival: float = 0.0, windup: float | None = None) -> Clip:
    """``transition_clip`` for a rollout already simulated and scored (no second simulation);
    ``arrival``: s of the ``planted`` end's last frames blended into the target's run-in
    (``arrival``; 0: none); ``windup``: the bound on the ``planted`` end's velocity-term back
    swing (rad; None: none; ``inertialize``)."""
    check_end(end)
    i_max = result.i_max if result.ok else 0
    sim = Clip(name, problem.rig.name, 1.0 / problem.frame_dt, rollout.qpos[: i_max + 1])
    times, frames = simulated_frames(sim, fps)
    goal = end_pose(problem, sim.qpos[-1], anchor)
    out = end_frames(problem, sim, times, frames, goal, end=end, place=anchor == "achieved",
                     arrival=arrival, windup=windup)
    notes = {"fitness": result.fitness, "i_max": result.i_max, "t_max": result.t_max,
             "anchor": anchor, "end": end}
    if arrival > 0:
        notes["arrival_s"] = arrival
    if windup is not None:
        notes["windup_rad"] = windup
    return Clip(name, problem.rig.name, fps, out, source="simulation", notes=notes)


def end_frames(problem, sim: Clip, times: np.ndarray, frames: np.ndarray, goal: np.ndarray, *,
               end: str, place: bool, arrival: float = 0.0,
               windup: float | None = None) -> np.ndarray:
    """The clip's frames (F, 7 + J) at ``times`` (F,) s with the ``end`` treatment: ``frames``
    (F, 7 + J) is ``sim`` at ``times`` (``simulated_frames``), ``goal`` (7 + J,) the last;
    ``arrival``: s of the ``planted`` end blended into the target's run-in (0: none);
    ``windup``: the ``planted`` end's velocity-term bound (rad; None: none)."""
    if end == "linear":
        return linear_end(frames, times, goal)
    if end == "planted":
        return planted_end_frames(problem, sim, times, goal, place=place, arrival=arrival,
                                  windup=windup)
    return inertialize(problem.rig.name, sim, times, goal, problem.goal.state.qvel)
