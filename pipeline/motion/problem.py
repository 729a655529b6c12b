"""One transition as an optimization problem: f(x) for x in [0, 1]^D (docs/design.md).

``build_problem(spec)`` loads the rig, the scene and both clips, takes the start state (source
clip at its leave time) and the goal state (target clip at its enter time, moved by
``root_offset`` in the source's heading frame and turned by ``heading``), and returns a
``TransitionProblem``. The expensive part (model, clips, states, simulator) is a ``_Core``
cached per process and shared by every sigma of a sweep: ``with_sigmas`` is free.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import numpy as np

from pipeline.clips import Kinematics, State, state_at, state_clip
from pipeline.motion import goals
from pipeline.motion.guesses import crossfade_controls
from pipeline.motion.params import ParameterSpace, control_curve, knots
from pipeline.motion.props import goal_transform
from pipeline.motion.result import STATUS_INVALID, STATUS_SHORT, EvalResult
from pipeline.motion.scene import build_model
from pipeline.motion.sim import BatchSimulator, Rollout, Schedule
from pipeline.motion.spec import Sigmas, TransitionSpec
from pipeline.motion.tail import clip_targets, extend
from pipeline.rig import load_rig

JERK_LOOKAROUND = 0.1  # s: the clip frames placed before and after the simulated ones (8.3)


@dataclass(frozen=True, eq=False)
class Goal:
    """The goal state, placed in the world, and the jerk boundary frames' body velocities."""

    state: State
    rel_pos: np.ndarray  # (B, 3) body positions relative to the root
    vel_before: np.ndarray  # (B, 3) source state 0.1 s before the leave time
    vel_after: np.ndarray  # (B, 3) goal-placed target state 0.1 s after the enter time


class _Core:
    """Everything of a problem that does not depend on the goal sigmas."""

    def __init__(self, spec: TransitionSpec, capacity: int, nthread: int):
        self.rig = load_rig(spec.rig)
        self.model = build_model(spec.rig, spec.environment)
        kin = Kinematics(self.rig, self.model)
        w = spec.velocity_window
        src_clip = _clip(spec.source, self.rig.name)
        tgt_clip = _clip(spec.target, self.rig.name)
        self.start = state_at(src_clip, spec.source.at, kin, window=w, field_name="from.at")
        before = state_at(src_clip, max(spec.source.at - JERK_LOOKAROUND, 0.0), kin, window=w)
        target = state_at(tgt_clip, spec.target.at, kin, window=w, field_name="to.at")
        after = state_at(tgt_clip, min(spec.target.at + JERK_LOOKAROUND, tgt_clip.duration),
                         kin, window=w)
        yaw, shift, pivot = _goal_transform(self.start, target, spec)
        goal_state = target.transformed(yaw, shift, pivot)
        self.goal = Goal(goal_state, goal_state.body_pos - goal_state.body_pos[0],
                         before.body_vel, after.transformed(yaw, shift, pivot).body_vel)
        self.space = ParameterSpace(spec.control_points, self.rig.joint_range,
                                    len(self.rig.torque_groups),
                                    self.rig.torque_max * spec.strength)  # the limits' bound
        lo, hi = self.rig.joint_range[:, 0], self.rig.joint_range[:, 1]
        self.start_angles = np.clip(self.start.qpos[7:], lo, hi)
        end_angles = np.clip(goal_state.qpos[7:], lo, hi)
        if spec.guess is None:
            self.initial_guess = self.space.initial_guess(
                self.start_angles, self.start.qvel[6:], end_angles, goal_state.qvel[6:])
        else:
            self.initial_guess = self.space.encode(crossfade_controls(
                self.space, src_clip, spec.source.at, tgt_clip, spec.target.at, spec.guess))
        self.tail_targets = None if spec.tail is None else clip_targets(
            tgt_clip, spec.target.at, spec.tail, self.model.opt.timestep, self.rig.joint_range)
        self.sim = BatchSimulator(self.model, self.rig, capacity=capacity, nthread=nthread,
                                  balance=spec.balance)
        if self.sim.balance is not None:  # brake to the goal's velocity (balance.py)
            self.sim.balance.set_reference(goal_state.qvel[:3])
        # the start state settles open-loop, with or without the balance layer
        settle = self.sim if spec.balance is None else BatchSimulator(self.model, self.rig,
                                                                      capacity=1)
        self.start = _settled(_above_ground(self.start, self.rig.name), settle,
                              self.start_angles, self.space.torque_max)
        self.importance = self.rig.importance
        names = self.rig.bone_names
        self.head, self.chest = names.index(self.rig.head_bone), names.index(self.rig.chest_bone)
        self.feet = [names.index(f) for f in self.rig.feet]
        self._first_frame: Rollout | None = None

    def first_frame(self) -> Rollout:
        """A one-frame rollout of the start state (one physics step holding the start pose):
        frame 0 of every rollout, since a frame is recorded before its step integrates."""
        if self._first_frame is None:
            hold = Schedule(self.start_angles[None], np.full((1, len(self.start_angles)),
                                                             self.space.torque_max))
            self._first_frame = self.sim.run(self.start.qpos, self.start.qvel, [hold])[0]
        return self._first_frame


SETTLE_TIME = 0.25  # s
MAX_SETTLE_DROP = 0.01  # m


def _settled(start: State, sim: BatchSimulator, angles: np.ndarray, torque: float) -> State:
    """The start state lowered by the few millimetres MuJoCo's soft contacts (and the servos'
    compliance) need to carry the body's weight.

    A clip's feet rest exactly on z = 0, where a soft contact carries no load yet, so an
    unsettled start drops about 1.5 mm in its first frames: a jolt the jerk goal would
    count as motion (about 200 m/s^3 in one frame). The drop is measured once per problem by
    holding the start pose, at rest, for SETTLE_TIME; only the root height changes.
    """
    n = max(1, int(round(SETTLE_TIME / sim.model.opt.timestep)))
    hold = Schedule(np.tile(angles, (n, 1)), np.full((n, len(angles)), torque))
    r = sim.run(start.qpos, np.zeros_like(start.qvel), [hold])[0]
    drop = float(r.qpos[-1, 2] - start.qpos[2])
    if r.status != "ok" or not (-MAX_SETTLE_DROP < drop < 0.0):
        return start
    qpos = start.qpos.copy()
    qpos[2] += drop
    body_pos = start.body_pos + np.array([0.0, 0.0, drop])
    return State(qpos, start.qvel, body_pos, start.body_vel)


GROUND_TOLERANCE = 0.0005  # m: a start pose this far below the ground is left as it is


def _above_ground(start: State, rig_name: str) -> State:
    """The start state raised out of the ground when its pose has a body below z = 0 by more
    than ``GROUND_TOLERANCE`` (a hand-made or authored pose with a foot some millimetres deep,
    which MuJoCo would push out in the first steps, a jolt, and which every exported frame 0
    would show; imported clips are already lifted out, ``clips/grounding.py``); only the root
    height changes. Poses on or above the ground are returned as they are."""
    from pipeline.clipend.leg_ik import solver_for

    depth = -solver_for(rig_name).lowest_point(start.qpos)
    if depth <= GROUND_TOLERANCE:
        return start
    qpos = start.qpos.copy()
    qpos[2] += depth
    return State(qpos, start.qvel, start.body_pos + np.array([0.0, 0.0, depth]), start.body_vel)


def _clip(state, rig_name):
    return state_clip(state, rig_name)


def _goal_transform(start: State, target: State, spec: TransitionSpec):
    """Yaw (rad), shift (3,) and pivot (3,) that put the target's root at the source root plus
    ``root_offset`` (source heading frame), facing the source heading plus ``heading``."""
    return goal_transform(start.qpos, target.qpos, spec.root_offset, spec.heading)


@functools.lru_cache(maxsize=16)
def _core(spec: TransitionSpec, capacity: int, nthread: int) -> _Core:
    return _Core(spec, capacity, nthread)


def build_problem(spec: TransitionSpec, *, capacity: int = 32, nthread: int = 1
                  ) -> "TransitionProblem":
    """The problem for ``spec``; the core is cached per process for every sigma of a sweep
    (and every min_duration: neither changes the model, the states or the simulator)."""
    core_spec = replace(spec.with_sigmas(Sigmas()), min_duration=0.0)
    return TransitionProblem(_core(core_spec, capacity, nthread), spec)


class TransitionProblem:
    """f(x) of docs/design.md#fitness for one transition. ``dim`` = 34 K; x in [0, 1]^dim."""

    def __init__(self, core: _Core, spec: TransitionSpec):
        self._core, self.spec = core, spec
        self.sigmas = spec.sigmas

    @property
    def dim(self) -> int:
        return self._core.space.dim

    @property
    def rig(self):
        return self._core.rig

    @property
    def start(self) -> State:
        return self._core.start

    @property
    def goal(self) -> Goal:
        return self._core.goal

    @property
    def space(self) -> ParameterSpace:
        return self._core.space

    @property
    def frame_dt(self) -> float:
        return self._core.sim.frame_dt

    def with_sigmas(self, sigmas: Sigmas) -> "TransitionProblem":
        return TransitionProblem(self._core, self.spec.with_sigmas(sigmas))

    def initial_guess(self) -> np.ndarray:
        return self._core.initial_guess.copy()

    def evaluate(self, x: np.ndarray) -> EvalResult:
        return self.evaluate_batch(np.asarray(x, dtype=float)[None, :])[0]

    def evaluate_batch(self, X: np.ndarray) -> list[EvalResult]:
        """Fitness and parts of every row of X (n, dim); never raises on the values of X."""
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.dim:
            raise ValueError(f"expected X of shape (n, {self.dim}), got {X.shape}")
        results: list[EvalResult | None] = [None] * len(X)
        valid = []
        for i, x in enumerate(X):
            if not np.all(np.isfinite(x)) or x.min() < 0.0 or x.max() > 1.0:
                results[i] = EvalResult.failed(STATUS_INVALID, "x outside the unit box or not finite")
            else:
                valid.append(i)
        rollouts = self.simulate(X[valid])
        for i, r in zip(valid, rollouts):
            results[i] = self.score(r)
        return results  # type: ignore[return-value]

    def simulate(self, X: np.ndarray) -> list[Rollout]:
        """Raw rollouts (all frames, before the cut) of the rows of X."""
        core = self._core
        return core.sim.run(core.start.qpos, core.start.qvel, [self.schedule(x) for x in X])

    def schedule(self, x: np.ndarray) -> Schedule:
        """The per-physics-step servo targets and torque limits of x."""
        core = self._core
        controls = core.space.decode(x)
        t_knots, values = knots(controls, core.start_angles)
        dt = core.model.opt.timestep
        n_steps = max(1, int(round(t_knots[-1] / dt)))
        curve = control_curve(t_knots, values, np.arange(n_steps) * dt)
        J = core.space.J
        targets, limits = curve[:, :J], curve[:, J + core.rig.joint_group]
        if core.tail_targets is not None:  # on into the target clip (pipeline.motion.tail)
            targets, limits = extend(targets, limits, core.tail_targets, dt, self.spec.tail.ramp)
        return Schedule(targets=targets, limits=limits)

    def score(self, r: Rollout) -> EvalResult:
        """Goals and total fitness of one rollout (docs/design.md#goals), cut at or after
        min_duration."""
        if r.status != "ok":
            return EvalResult.failed(r.status, r.reason)
        first = goals.first_cut_frame(r.times, self.spec.min_duration)
        if first >= len(r.times):
            return EvalResult.failed(STATUS_SHORT, f"the simulation ends at t = "
                                     f"{r.times[-1]:.3f} s, before min_duration = "
                                     f"{self.spec.min_duration:g} s")
        return self._score_at(r, first=first)

    def hard_cut(self) -> EvalResult:
        """The zero-length transition: eq. 8.14 with the cut at the first frame, the start state
        itself (whatever min_duration says). It does not depend on x: it is what a thesis run
        (min_duration = 0) scores for any sample cut at i_max = 0, the "do nothing" baseline a
        run's best must beat to count as a transition (``pipeline.motion.run_status``)."""
        return self._score_at(self._core.first_frame(), first=0, last=0)

    def _score_at(self, r: Rollout, *, first: int, last: int | None = None) -> EvalResult:
        """Fitness with the cut at argmax f_E over frames first..last (inclusive; None = all)."""
        core, s = self._core, self.sigmas
        goal, k = core.goal, core.importance
        root = r.body_pos[:, 0]
        mu_p = goals.pose_error(r.body_pos - root[:, None], goal.rel_pos, k)
        mu_r = goals.root_error(root, goal.state.root_pos)
        mu_v = goals.velocity_error(r.body_vel, goal.state.body_vel, k)
        f_e = goals.pose_fitness(mu_p, mu_r, mu_v, s.P, s.R, s.V)
        i = goals.cut_index(f_e if last is None else f_e[:last + 1], first)
        vel = np.concatenate([goal.vel_before[None], r.body_vel[:i + 1], goal.vel_after[None]])
        t = np.concatenate([[-JERK_LOOKAROUND], r.times[:i + 1], [r.times[i] + JERK_LOOKAROUND]])
        mu_j = goals.jerk_error(vel, t)
        mu_d = goals.collision_error(r.touching[:i + 1, core.head], r.touching[:i + 1, core.chest],
                                     self.spec.head_penalty, self.spec.chest_penalty)
        f = goals.total_fitness(float(f_e[i]), mu_j, mu_d, s.J, s.D)
        mu_s = float("nan")
        if np.isfinite(s.S):  # docs/design.md#optional-goals; off = the thesis's fitness
            feet = core.feet
            mu_s = goals.foot_slip(r.body_vel[:i + 1, feet], r.touching[:i + 1, feet])
            f *= goals.optional_factor(mu_s, s.S)
        if not np.isfinite(f):
            return EvalResult.failed("diverged", "non-finite fitness")
        return EvalResult(fitness=min(max(f, 0.0), 1.0), f_E=float(f_e[i]), mu_P=float(mu_p[i]),
                          mu_R=float(mu_r[i]), mu_V=float(mu_v[i]), mu_J=mu_j, mu_D=mu_d,
                          i_max=i, t_max=float(r.times[i]), mu_S=mu_s)
