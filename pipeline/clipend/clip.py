"""The exported transition clip (DESIGN §7, thesis 8.3).

The cut trajectory (simulated frames up to i_max) resampled at the export frame rate, its end
treated so the clip ends exactly on the target clip's frame at its enter time (``end``):

- ``"planted"`` (default): ``"inertialize"`` onto the goal pose placed on the foot the
  simulation planted (``pipeline.clipend.placement``), the root's ground velocity inertialized
  too, so the clip enters the target at the target's speed;
- ``"inertialize"``: the remaining offset decays with continuous velocity and planted
  feet stay planted (``pipeline.clipend.inertialize``, issue 12), at the "achieved" anchor,
  the root's ground velocity the simulation's;
- ``"linear"``: the thesis's: the last ``BLEND_TIME`` seconds blended linearly into the goal
  pose (kept for the thesis manifests and for comparison).

Where that last frame stands (``anchor``; with ``"achieved"``, the ``"planted"`` end moves it
further, onto the simulation's planted foot):

- ``"achieved"`` (default): the target's pose and heading as the goal transform places them,
  but at the ground position (x, y) the simulated character actually reached at the cut. The
  target clip then continues from where the character is, as an engine playing it with root
  motion does. The root goal's residual (mu_R) is not dragged away in the blend: dragging a
  body 0.2 m in 0.2 s is 1 m/s of foot sliding, more than any crossfade.
- ``"goal"``: exactly the goal placement, residual and all (the thesis's literal reading).
"""

from __future__ import annotations

import numpy as np

from pipeline.clips.clip import Clip, quat_slerp
from pipeline.clipend.inertialize import DEFAULT_END, check_end

BLEND_TIME = 0.2  # s


def blend_weight(t: np.ndarray, end: float, blend: float = BLEND_TIME) -> np.ndarray:
    """0 before ``end - blend``, rising linearly to 1 at ``end`` (times in s)."""
    if blend <= 0:
        return (t >= end).astype(float)
    return np.clip((t - (end - blend)) / blend, 0.0, 1.0)


ANCHORS = ("achieved", "goal")


def end_pose(problem, cut_qpos: np.ndarray, anchor: str = "achieved") -> np.ndarray:
    """The clip's last frame (7 + J,): the goal pose, anchored as ``anchor`` says."""
    if anchor not in ANCHORS:
        raise ValueError(f"anchor must be one of {ANCHORS}, got {anchor!r}")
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
                    anchor: str = "achieved", end: str = DEFAULT_END) -> Clip:
    """``transition_clip`` for a rollout already simulated and scored (no second simulation)."""
    check_end(end)
    i_max = result.i_max if result.ok else 0
    sim = Clip(name, problem.rig.name, 1.0 / problem.frame_dt, rollout.qpos[: i_max + 1])
    times, frames = simulated_frames(sim, fps)
    goal = end_pose(problem, sim.qpos[-1], anchor)
    if end == "linear":
        out = linear_end(frames, times, goal)
    elif end == "planted":
        out = planted_end_frames(problem, sim, times, goal, place=anchor == "achieved")
    else:
        from pipeline.clipend.inertialize import inertialize

        out = inertialize(problem.rig.name, sim, times, goal, problem.goal.state.qvel)
    notes = {"fitness": result.fitness, "i_max": result.i_max, "t_max": result.t_max,
             "anchor": anchor, "end": end}
    return Clip(name, problem.rig.name, fps, out, source="simulation", notes=notes)


def planted_end_frames(problem, sim: Clip, times: np.ndarray, goal: np.ndarray, *,
                       place: bool = True) -> np.ndarray:
    """The ``"planted"`` end (F, 7 + J): the goal pose placed on the simulation's planted foot
    (``placement``; not with ``place`` False: the "goal" anchor), the offset inertialized with the feet held and the root's ground velocity
    brought to the goal's, then the whole clip lifted above the ground (``ground``: the
    soft contacts let landings sink)."""
    from pipeline.clipend.inertialize import inertialize, sim_frames
    from pipeline.clipend.ground import lift_above_ground
    from pipeline.clipend.leg_ik import solver_for
    from pipeline.clipend.placement import planted_end

    solver, window = solver_for(problem.rig.name), None
    if place:
        goal, window = planted_end(solver, sim_frames(solver.model, sim, times)[0], times, goal)
    out = inertialize(problem.rig.name, sim, times, goal, problem.goal.state.qvel,
                      ground_velocity=True, hold_feet=True, window=window)
    return lift_above_ground(solver, out)


def simulated_frames(sim: Clip, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """The clip's times (F,) s and the simulated motion ``sim`` at them (F, 7 + J), before any
    end treatment: whole frames at ``fps``, lasting the cut time rounded up to a frame (past
    the cut, less than a frame, the cut pose is held)."""
    n = int(np.ceil(sim.duration * fps - 1e-9)) + 1
    times = np.arange(n) / fps
    return times, np.array([sim.sample(min(t, sim.duration)) for t in times])


def linear_end(frames: np.ndarray, times: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The thesis's end: the last ``BLEND_TIME`` s of ``frames`` (F, 7 + J) at ``times`` (F,)
    blended linearly (root rotation by slerp) onto ``goal`` (7 + J,)."""
    end = times[-1]
    w = blend_weight(times, end, min(BLEND_TIME, end))
    out = frames + w[:, None] * (goal - frames)
    for i, wi in enumerate(w):
        out[i, 3:7] = quat_slerp(frames[i, 3:7], goal[3:7], float(wi))
    out[-1] = goal
    return out
