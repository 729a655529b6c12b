"""Prototype (single simulation, plain mj_step loop) of balance feedback on the servo targets
for transitions out of moving clips. Used to choose the layer's formula and gains before it went
into the batched simulator (pipeline/motion/balance.py); kept to reproduce the numbers quoted in
the issue. Not a test.

    python benchmarks/proto_balance.py --guess crossfade --T 1.0 --gains 0.6,0.25,0.3,0.1

Target trajectories: ``thesis`` (the problem's initial guess), ``crossfade`` (the crossfade's
joint angles, every physics step, over T s, then the target pose held), ``hold`` (the start
pose, then the target pose after T). Prints hips height, falls, fitness.
"""

from __future__ import annotations

import argparse
import math

import mujoco
import numpy as np

from pipeline.clips import load_clip
from pipeline.motion import ClipState, Sigmas, TransitionSpec, build_problem
from pipeline.motion.falls import rollout_fall
from pipeline.motion.sim import Rollout


def crossfade_targets(problem, spec, T: float, n: int, dt: float, delay: float = 0.0
                      ) -> np.ndarray:
    src = load_clip(spec.source.clip, rig=spec.rig)
    tgt = load_clip(spec.target.clip, rig=spec.rig)
    lo, hi = problem.rig.joint_range[:, 0], problem.rig.joint_range[:, 1]
    out = np.empty((n, problem.rig.n_joints))
    for s in range(n):
        t = s * dt
        w = min(max(t - delay, 0.0) / T, 1.0)
        w = w * w * (3 - 2 * w)  # smoothstep: no velocity jump at either end
        a = src.sample(min(spec.source.at + t, src.duration))[7:]
        b = tgt.sample(min(max(spec.target.at - T - delay + t, 0.0), tgt.duration))[7:]
        out[s] = np.clip(a + w * (b - a), lo, hi)
    return out


def yaw_pitch_roll(q):
    w, x, y, z = q
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    return yaw, pitch, roll


class Feedback:
    """SIMBICON-style corrections (rad) of the servo targets from the COM state."""

    def __init__(self, rig, model, gains):
        self.cd, self.cv, self.ad, self.av, self.torso = gains
        j = {n: i for i, n in enumerate(rig.joint_names)}
        self.hip_flex = (j["LeftUpperLeg_flex"], j["RightUpperLeg_flex"])
        self.hip_abd = (j["LeftUpperLeg_abduct"], j["RightUpperLeg_abduct"])
        self.ankle = (j["LeftFoot_flex"], j["RightFoot_flex"])
        self.feet = [model.body(f).id for f in ("LeftFoot", "RightFoot")]
        self.root = model.body("Hips").id
        self.touch = [model.sensor_adr[model.sensor(f"touch_{f}").id] for f in ("LeftFoot", "RightFoot")]
        self.prev = None
        self.support = None

    def __call__(self, m, d, dt):
        c = d.subtree_com[self.root].copy()
        v = (c - self.prev) / dt if self.prev is not None else d.qvel[:3].copy()
        self.prev = c
        contact = [d.sensordata[a] > 0 for a in self.touch]
        fp = [d.xpos[b] for b in self.feet]
        if contact[0] and contact[1]:
            sup, stance = 0.5 * (fp[0] + fp[1]), None
        elif contact[0] or contact[1]:
            k = 0 if contact[0] else 1
            sup, stance = fp[k], k
        else:
            sup, stance = (self.support if self.support is not None else 0.5 * (fp[0] + fp[1])), None
        self.support = sup
        yaw, pitch, roll = yaw_pitch_roll(d.xquat[self.root])
        cy, sy = math.cos(yaw), math.sin(yaw)
        off = c[:2] - sup[:2]
        dfw, dlat = cy * off[0] + sy * off[1], -sy * off[0] + cy * off[1]
        vfw, vlat = cy * v[0] + sy * v[1], -sy * v[0] + cy * v[1]
        corr = np.zeros(m.nu)
        legs = (0, 1) if stance is None else (stance,)
        if stance is not None:
            sw = 1 - stance
            corr[self.hip_flex[sw]] += self.cd * dfw + self.cv * vfw
            sign = 1.0 if sw == 0 else -1.0
            corr[self.hip_abd[sw]] += sign * (self.cd * dlat + self.cv * vlat)
        for k in legs:
            corr[self.ankle[k]] += self.ad * dfw + self.av * vfw
            # keep the pelvis upright in the world: a pitched-forward pelvis extends the hip,
            # a rolled one abducts the hip on the side that rose
            corr[self.hip_flex[k]] -= self.torso * pitch
            corr[self.hip_abd[k]] += self.torso * roll * (1.0 if k == 0 else -1.0)
        return corr


def simulate(problem, targets, limits, fb, ff: float):
    core = problem._core
    m = core.model
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = core.start.qpos, core.start.qvel
    spf = core.sim.steps_per_frame
    n = len(targets)
    rig = problem.rig
    ids = [m.body(b.body).id for b in rig.bones]
    touch = [m.sensor_adr[m.sensor(f"touch_{b.name}").id] for b in rig.bones]
    lo, hi = rig.joint_range[:, 0], rig.joint_range[:, 1]
    kp, kd = rig.kp, rig.kd
    vel = np.gradient(targets, m.opt.timestep, axis=0) if ff else np.zeros_like(targets)
    frames = {"qpos": [], "pos": [], "cvel": [], "com": [], "touch": []}
    acc = np.zeros(len(ids), bool)
    saved = m.actuator_forcerange.copy()
    try:
        for s in range(n):
            ctrl = targets[s] + ff * (kd / kp) * vel[s]
            if fb is not None:
                ctrl = ctrl + fb(m, d, m.opt.timestep)
            d.ctrl[:] = np.clip(ctrl, lo, hi)
            m.actuator_forcerange[:, 0], m.actuator_forcerange[:, 1] = -limits[s], limits[s]
            if s % spf == 0:
                frames["qpos"].append(d.qpos.copy())
            mujoco.mj_step(m, d)
            acc |= d.sensordata[touch] > 0
            if s % spf == 0:
                frames["pos"].append(d.xpos[ids].copy())
                frames["cvel"].append(d.cvel[ids].copy())
                frames["com"].append(d.subtree_com[ids[0]].copy())
                frames["touch"].append(acc.copy())
                acc[:] = False
    finally:
        m.actuator_forcerange[:] = saved
    pos, cvel = np.array(frames["pos"]), np.array(frames["cvel"])
    com = np.array(frames["com"])
    w, r = cvel[..., :3], pos - com[:, None, :]
    body_vel = cvel[..., 3:] + np.cross(w, r)
    F = len(pos)
    return Rollout(np.arange(F) * core.sim.frame_dt, np.array(frames["qpos"]), pos, body_vel,
                   np.array(frames["touch"]))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--from", dest="source", default="walk")
    ap.add_argument("--from-at", type=float, default=0.8)
    ap.add_argument("--to", dest="target", default="crouch")
    ap.add_argument("--guess", default="crossfade", choices=("thesis", "crossfade", "hold"))
    ap.add_argument("--T", type=float, default=1.0, help="crossfade / hold length, s")
    ap.add_argument("--hold", type=float, default=0.8, help="s simulated after T")
    ap.add_argument("--torque", type=float, default=0.8, help="fraction of the max torque")
    ap.add_argument("--gains", default="", help="cd,cv,ad,av,torso (empty: no feedback)")
    ap.add_argument("--ff", type=float, default=0.0, help="target-velocity feed-forward, 0..1")
    ap.add_argument("--forward", type=float, default=0.6)
    ap.add_argument("--sigma-J", type=float, default=1000.0)
    a = ap.parse_args()
    spec = TransitionSpec(source=ClipState(a.source, a.from_at), target=ClipState(a.target, 0.0),
                          root_offset=(a.forward, 0.0), sigmas=Sigmas(J=a.sigma_J))
    p = build_problem(spec)
    dt = p._core.model.opt.timestep
    J = p.rig.n_joints
    if a.guess == "thesis":
        sched = p.schedule(p.initial_guess())
        targets, limits = sched.targets, sched.limits
    else:
        n = int(round((a.T + a.hold) / dt))
        if a.guess == "crossfade":
            targets = crossfade_targets(p, spec, a.T, n, dt)
        else:
            targets = np.where(np.arange(n)[:, None] * dt < a.T, p._core.start_angles,
                               np.clip(p.goal.state.qpos[7:], p.rig.joint_range[:, 0],
                                       p.rig.joint_range[:, 1]))
        limits = np.full((n, J), a.torque * p.rig.torque_max)
    fb = None
    if a.gains:
        fb = Feedback(p.rig, p._core.model, [float(g) for g in a.gains.split(",")])
    ro = simulate(p, targets, limits, fb, a.ff)
    r = p.score(ro)
    fall = rollout_fall(p, ro)
    every = max(1, int(round(0.1 / p.frame_dt)))
    print(f"{a.guess} T={a.T} torque={a.torque} gains=[{a.gains}] ff={a.ff}: f = {r.fitness:.3g}"
          f" cut {r.t_max:.2f} s mu_P {r.mu_P:.4f} mu_R {r.mu_R:.3f} mu_V {r.mu_V:.3f} "
          f"mu_J {r.mu_J:.3g}; fell {fall.fell} {fall.reason} (frame {fall.frame})")
    print("  hips:", " ".join(f"{h:.2f}" for h in ro.body_pos[::every, 0, 2]))
    print("  root x:", " ".join(f"{h:.2f}" for h in ro.body_pos[::every, 0, 0]))


if __name__ == "__main__":
    main()
