"""Batched MuJoCo simulation of control schedules (docs/design.md#simulation).

Each simulation starts from ``mj_resetData`` plus the start state (solver warm-start cleared),
so a result never depends on what ran before it, and ``mujoco.batch`` keeps every simulation
bit-identical to a plain ``mj_step`` loop at any thread count or batch composition. The
per-step Python work is two array writes for the whole batch (servo targets into ``ctrl``,
the group torque limits into the per-simulation ``actuator_forcerange``), so it is spread
over the batch instead of paid per simulation.

Goal frames are recorded every ``steps_per_frame`` physics steps from MuJoCo's own kinematics
(body positions, exact body velocities from ``cvel``) and contact sensors.

With ``balance`` gains (``pipeline.motion.balance``) every step's servo targets are corrected
from each simulation's own state before they are written; without them the loop is exactly the
open-loop one.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco.batch import Batch, SimulationError

from pipeline.rig import Rig
from pipeline.motion.balance import BalanceGains, BalanceLayer, Frames
from pipeline.motion.scene import touch_sensor_index

# bad qpos, qvel and qacc are consecutive in mjtWarning: a slice is a view, not a fancy-index copy
_W = mujoco.mjtWarning
_BAD_WARNINGS = slice(int(_W.mjWARN_BADQPOS), int(_W.mjWARN_BADQACC) + 1)
assert _BAD_WARNINGS.stop - _BAD_WARNINGS.start == 3  # qpos, qvel, qacc and nothing else


@dataclass(frozen=True)
class Schedule:
    """One simulation's controls: ``targets`` (S, J) servo targets (rad) and ``limits`` (S, J)
    per-actuator torque limits (N m) for each of its S physics steps."""

    targets: np.ndarray
    limits: np.ndarray

    @property
    def n_steps(self) -> int:
        return self.targets.shape[0]


@dataclass
class Rollout:
    """Goal frames of one simulation: F = n_steps // steps_per_frame + 1 frames at
    times (F,) s; qpos (F, nq); body_pos, body_vel (F, B, 3) world m and m/s; touching (F, B)
    bool: the bone body touched the world in a physics step since the previous frame. status is "ok" or "diverged" with a reason;
    a diverged rollout keeps the frames before the failure."""

    times: np.ndarray
    qpos: np.ndarray
    body_pos: np.ndarray
    body_vel: np.ndarray
    touching: np.ndarray
    status: str = "ok"
    reason: str = ""


class BatchSimulator:
    """Runs up to ``capacity`` schedules at once on one model, on ``nthread`` threads, with the
    balance feedback layer when ``balance`` gains are given."""

    def __init__(self, model: mujoco.MjModel, rig: Rig, *, capacity: int = 32, nthread: int = 1,
                 balance: BalanceGains | None = None):
        self.model, self.rig = model, rig
        self.capacity = capacity
        self.steps_per_frame = max(1, int(round(1.0 / (rig.goal_rate * model.opt.timestep))))
        self.frame_dt = self.steps_per_frame * model.opt.timestep
        self.batch = Batch(model, nsim=capacity, nthread=nthread)
        b = self.batch
        self._ctrl, self._qpos, self._qvel = b.bind("ctrl"), b.bind("qpos"), b.bind("qvel")
        self._xpos, self._cvel = b.bind("xpos"), b.bind("cvel")
        self._com, self._sensor = b.bind("subtree_com"), b.bind("sensordata")
        self._forcerange = b.expand("actuator_forcerange")
        self._prefix = [np.arange(k, dtype=np.int32) for k in range(capacity + 1)]
        ids = [model.body(bone.body).id for bone in rig.bones]
        if ids != list(range(ids[0], ids[0] + len(ids))):
            raise ValueError("rig bones must be contiguous MuJoCo bodies in id order")
        self._bodies = slice(ids[0], ids[0] + len(ids))
        self._root = int(model.body_rootid[ids[0]])
        touch = touch_sensor_index(model, rig)
        self._touch = slice(int(touch[0]), int(touch[0]) + len(touch))
        if list(touch) != list(range(touch[0], touch[0] + len(touch))):
            raise ValueError("contact sensors must be contiguous, in bone order")
        self.balance = None if balance is None else BalanceLayer(
            balance, rig.joint_names, rig.joint_range, capacity, model.opt.timestep)
        if self.balance is not None:
            self._xmat = b.bind("xmat")
            bones = rig.bone_names
            self._feet = np.array([ids[bones.index(f"{s}Foot")] for s in ("Left", "Right")])
            self._foot_touch = np.array([touch[bones.index(f"{s}Foot")] for s in ("Left", "Right")])

    def run(self, qpos0: np.ndarray, qvel0: np.ndarray, schedules: list[Schedule]) -> list[Rollout]:
        """Simulate every schedule from the same start state (qpos0 (nq,), qvel0 (nv,))."""
        out: list[Rollout] = []
        for lo in range(0, len(schedules), self.capacity):
            out.extend(self._run_chunk(qpos0, qvel0, schedules[lo:lo + self.capacity]))
        return out

    def _run_chunk(self, qpos0, qvel0, schedules: list[Schedule]) -> list[Rollout]:
        # longest first, so the simulations still running are always a prefix [0, k)
        order = sorted(range(len(schedules)), key=lambda i: -schedules[i].n_steps)
        sched = [schedules[i] for i in order]
        n, spf = len(sched), self.steps_per_frame
        n_frames = np.array([s.n_steps // spf + 1 for s in sched])
        last = (n_frames - 1) * spf  # a simulation steps until its last frame is recorded
        targets, ranges = self._padded_controls(sched, int(last[0]) + 1)
        rec = _Recorder(n, int(n_frames[0]), self._bodies.stop - self._bodies.start,
                        self.model.nq)
        self.batch.reset(np.arange(n), stage=mujoco.mjtStage.mjSTAGE_NONE)
        self._qpos[:n], self._qvel[:n] = qpos0, qvel0
        failed: dict[int, str] = {}
        running = np.searchsorted(-last, -np.arange(int(last[0]) + 1), side="right")
        layer = self.balance
        if layer is not None:
            layer.reset(qvel0)
        for step, k in enumerate(running.tolist()):
            ids = self._prefix[k] if not failed else np.array(
                [i for i in range(k) if i not in failed], dtype=np.int32)
            if ids.size == 0:
                break
            if layer is None:
                self._ctrl[:k] = targets[step, :k]
            else:
                self._ctrl[:k] = layer.targets(targets[step, :k], step, self._frames(k),
                                               left=last[:k] - step)
            self._forcerange[:k] = ranges[step, :k]
            frame = step % spf == 0
            if frame:
                rec.qpos[:k, step // spf] = self._qpos[:k]
            self._step(ids if failed or k < self.capacity else None, step, failed)
            # contacts of every step, not only of frame steps, so short touches count
            np.logical_or(rec.touch_acc[:k], self._sensor[:k, self._touch] > 0,
                          out=rec.touch_acc[:k])
            if frame:
                self._record(rec, k, step // spf, failed)
        rec.finish()
        for i in range(n):
            if i not in failed and not rec.finite(i, int(n_frames[i])):
                failed[i] = "diverged (non-finite state)"
        rollouts = [rec.rollout(i, int(n_frames[i]), self.frame_dt, failed.get(i, ""))
                    for i in range(n)]
        out: list[Rollout] = [None] * n  # type: ignore[list-item]
        for pos, i in enumerate(order):
            out[i] = rollouts[pos]
        return out

    def _frames(self, k: int) -> Frames:
        """What the balance layer reads of the first k simulations (see ``balance.Frames``)."""
        return Frames(com=self._com[:k, self._root], feet=self._xpos[:k, self._feet],
                      touch=self._sensor[:k, self._foot_touch], xmat=self._xmat[:k, self._root])

    def _padded_controls(self, sched: list[Schedule], n_steps: int):
        """(n_steps, n, J) targets and (n_steps, n, J, 2) force ranges (step-major, so one
        step's rows are contiguous). A simulation steps one row past its schedule at most (to
        record its last frame), so only that one row holds the schedule's last values; rows
        after it are never read (the running simulations are a prefix) and stay unset."""
        n, J = len(sched), self.model.nu
        targets = np.empty((n_steps, n, J))
        ranges = np.empty((n_steps, n, J, 2))
        for i, s in enumerate(sched):
            m = min(s.n_steps, n_steps)
            targets[:m, i], ranges[:m, i, :, 1] = s.targets[:m], s.limits[:m]
            if m < n_steps:
                targets[m, i], ranges[m, i, :, 1] = s.targets[m - 1], s.limits[m - 1]
            np.negative(ranges[:m + 1, i, :, 1], out=ranges[:m + 1, i, :, 0])
        return targets, ranges

    def _step(self, ids, step: int, failed: dict[int, str]) -> None:
        try:
            if ids is None or ids.dtype == np.int32:
                # ids are sorted, unique, in range and int32 by construction: skip the public
                # wrapper's re-validation, which costs as much as a tenth of a physics step
                self.batch._check(ids, self.batch._b.step(ids, 1, 0))
            else:
                self.batch.step(ids)
        except SimulationError as exc:  # those simulations kept their state; drop them
            for i in exc.ids:
                failed[int(i)] = (f"MuJoCo error at t={step * self.model.opt.timestep:.4f}s: "
                                  f"{self.batch.error(int(i))}")

    def _record(self, rec: "_Recorder", k: int, f: int, failed: dict[int, str]) -> None:
        b = self._bodies
        rec.body_pos[:k, f] = self._xpos[:k, b]
        rec.cvel[:k, f] = self._cvel[:k, b]
        rec.com[:k, f] = self._com[:k, self._root]
        rec.touching[:k, f] = rec.touch_acc[:k]
        rec.touch_acc[:k] = False
        # MuJoCo's bad-qpos/qvel/qacc warnings also fire on NaN/inf, so this catches divergence
        # at the frame it happens; the finiteness of what was recorded is checked once, at the end
        bad = self.batch.warning[:k, _BAD_WARNINGS, 0]
        if not bad.any():
            return
        for i in np.flatnonzero(bad.any(axis=1)):
            if int(i) not in failed:
                failed[int(i)] = f"diverged at t={f * self.frame_dt:.4f}s (bad qacc/qpos or NaN)"


class _Recorder:
    """Frame buffers for one chunk of simulations."""

    def __init__(self, n: int, F: int, B: int, nq: int):
        self.qpos = np.zeros((n, F, nq))
        self.body_pos = np.zeros((n, F, B, 3))
        self.body_vel = np.zeros((n, F, B, 3))
        self.touching = np.zeros((n, F, B), dtype=bool)
        self.touch_acc = np.zeros((n, B), dtype=bool)
        self.cvel = np.zeros((n, F, B, 6))
        self.com = np.zeros((n, F, 3))

    def finish(self) -> None:
        """Body linear velocities from cvel, [angular, linear] at the root's subtree com, moved
        to each body origin: v_b = v + w x (x_b - c). One vectorised pass for all frames."""
        w, r = self.cvel[..., :3], self.body_pos - self.com[:, :, None, :]
        out = self.body_vel
        out[:] = self.cvel[..., 3:]
        # w x r, written out: np.cross costs more in axis handling than in arithmetic here
        out[..., 0] += w[..., 1] * r[..., 2] - w[..., 2] * r[..., 1]
        out[..., 1] += w[..., 2] * r[..., 0] - w[..., 0] * r[..., 2]
        out[..., 2] += w[..., 0] * r[..., 1] - w[..., 1] * r[..., 0]

    def finite(self, i: int, n_frames: int) -> bool:
        return bool(np.isfinite(self.qpos[i, :n_frames]).all()
                    and np.isfinite(self.body_vel[i, :n_frames]).all())

    def rollout(self, i: int, n_frames: int, frame_dt: float, failure: str) -> Rollout:
        return Rollout(times=np.arange(n_frames) * frame_dt, qpos=self.qpos[i, :n_frames],
                       body_pos=self.body_pos[i, :n_frames], body_vel=self.body_vel[i, :n_frames],
                       touching=self.touching[i, :n_frames],
                       status="diverged" if failure else "ok", reason=failure)
