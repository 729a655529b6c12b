"""Balance feedback on the servo targets (docs/moving.md): an optional layer, SIMBICON-style.

Open-loop servo targets from a state with momentum topple the character
(docs/design.md#moving-transitions). This layer adds, every physics step, corrections to the
optimized targets computed from the body's
state, the way SIMBICON (Yin, Loken and van de Panne 2007) closes its loop:

- support: the feet touching the ground (their contact sensors); the support point is the
  touching foot's ankle, the midpoint of both when both touch, the last one when none does;
- d = c - p: the horizontal offset (m) of the centre of mass c from the support point p, and
  v: the centre of mass's horizontal velocity (m/s) relative to the reference velocity (the
  goal's root velocity, the one the transition should end with: zero for a standing or
  crouching target, so the layer brakes; the walk's for a walking target, so it lets the body
  fall forward into the walk), both in the pelvis's heading frame (forward, left);
- swing hip (the leg whose foot is in the air while the other one stands), foot placement:
  flex += step_d * d_fwd + step_v * v_fwd; abduction += s (step_d * d_left + step_v * v_left)
  with s = +1 for the left leg, -1 for the right (abduction moves each leg outwards);
- stance ankle (each standing foot), ankle strategy: flex += ankle_d * d_fwd + ankle_v * v_fwd
  (plantarflexion pushes the body back);
- stance hip, the pelvis kept upright in the world: flex -= torso * pitch, abduction +=
  s * torso * roll (pitch > 0: leaning forward; roll > 0: the left side up);

every correction clipped to +-``limit`` rad and the corrected targets to the joint range. With
``fade`` > 0 s the corrections are scaled by min(1, r / fade), r the time (s) left in the
simulation's schedule, so they vanish at its end and the servos settle on the optimized targets
themselves (the end pose is then the optimizer's, not the layer's; 0: no fade). The
corrections are recomputed every ``UPDATE_EVERY`` physics steps (1: every step) and held in
between; the state is read from what the previous physics step computed (MuJoCo
fills positions, the centre of mass and contacts at the start of a step), so the loop has one
step (1/240 s) of delay; the velocity is the centre of mass's finite difference since the
previous update (the start state's root velocity at the first). There are no corrections on
the first step (nothing is computed yet). Every quantity is per simulation and computed
elementwise (no BLAS, whose kernels round differently for other batch sizes), so a result
never depends on the batch it ran in. Units: angles rad, lengths m, times s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from pipeline.errors import ConfigError

_LEGS = ("Left", "Right")
_SIDE = np.array([1.0, -1.0])  # abduction sign per leg (outwards = +)
# physics steps per update. Every update costs the batch about 0.1 ms of numpy work, whatever
# the number of simulations still running; measured on walk -> crouch's crossfade guesses,
# updating every 2 steps (120 Hz) still balances, every 4 (60 Hz) lets every guess fall
# forward (the 17 ms delay destabilizes the ankle and pelvis loops), so every step it is.
UPDATE_EVERY = 1


@dataclass(frozen=True)
class BalanceGains:
    """Feedback gains (see the module docstring). step_d, ankle_d: rad/m; step_v, ankle_v:
    rad/(m/s); torso: rad/rad; limit: rad; fade: s (0 = none). Defaults: measured on walk ->
    crouch (docs/moving.md)."""

    step_d: float = 0.3
    step_v: float = 0.3
    ankle_d: float = 0.5
    ankle_v: float = 0.2
    torso: float = 1.0
    limit: float = 0.6
    fade: float = 0.0

    NAMES = ("step_d", "step_v", "ankle_d", "ankle_v", "torso", "limit", "fade")
    OPTIONAL = ("fade",)  # left out of a spec's identity at 0, so older runs keep their ids

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0:
                raise ConfigError(f"a balance gain must be a finite number >= 0, got {v!r}",
                                  field=f"balance.{f.name}")
            object.__setattr__(self, f.name, float(v))


@dataclass(frozen=True)
class Frames:
    """Per-simulation state the layer reads, as views into the batch (k = simulations running).

    com: (k, 3) centre of mass (m); feet: (k, 2, 3) left/right ankle positions (m); touch: (k, 2)
    foot contact sensor values; xmat: (k, 9) pelvis orientation (row-major rotation matrix)."""

    com: np.ndarray
    feet: np.ndarray
    touch: np.ndarray
    xmat: np.ndarray


class BalanceLayer:
    """The corrections of ``BalanceGains`` for a batch of up to ``capacity`` simulations.

    joint_names: (J,) the rig's hinge names; joint_range: (J, 2) rad; dt: physics step (s).
    """

    def __init__(self, gains: BalanceGains, joint_names: tuple[str, ...],
                 joint_range: np.ndarray, capacity: int, dt: float):
        self.gains, self.dt = gains, float(dt)
        j = {n: i for i, n in enumerate(joint_names)}
        self.flex = np.array([j[f"{s}UpperLeg_flex"] for s in _LEGS])
        self.abduct = np.array([j[f"{s}UpperLeg_abduct"] for s in _LEGS])
        self.ankle = np.array([j[f"{s}Foot_flex"] for s in _LEGS])
        self._cols = np.concatenate([self.flex, self.abduct, self.ankle])  # the joints touched
        self._lo, self._hi = joint_range[self._cols, 0], joint_range[self._cols, 1]
        self._prev = np.zeros((capacity, 3))
        self._support = np.zeros((capacity, 2))
        self._corr = np.zeros((capacity, 6))
        self._vel0 = np.zeros(3)
        self._vref = np.zeros(3)

    def set_reference(self, vel: np.ndarray) -> None:
        """The reference velocity (3,) m/s; only its horizontal part is used."""
        self._vref = np.array([float(vel[0]), float(vel[1]), 0.0])

    def reset(self, vel0: np.ndarray) -> None:
        """Start a chunk: ``vel0`` (3,) the start state's root velocity (m/s)."""
        self._vel0 = np.asarray(vel0, dtype=float)[:3].copy()

    def targets(self, base: np.ndarray, step: int, state: Frames,
                left: np.ndarray | None = None) -> np.ndarray:
        """base (k, J) rad, the optimized targets of this step -> the corrected targets.
        left (k,): physics steps left in each simulation's schedule (used by ``fade``)."""
        k = base.shape[0]
        if step == 0:
            return base
        if (step - 1) % UPDATE_EVERY == 0:
            self._update(k, step, state)
        out = base.copy()
        cols = self._cols
        corr = self._corr[:k]
        if self.gains.fade > 0 and left is not None:
            corr = corr * fade_weight(left * self.dt, self.gains.fade)[:, None]
        out[:, cols] = np.clip(base[:, cols] + corr, self._lo, self._hi)
        return out

    def _update(self, k: int, step: int, state: Frames) -> None:
        c = state.com
        if step == 1:
            vel = np.broadcast_to(self._vel0, (k, 3))
            self._support[:k] = 0.5 * (state.feet[:, 0, :2] + state.feet[:, 1, :2])
        else:
            vel = (c - self._prev[:k]) / (UPDATE_EVERY * self.dt)
        self._prev[:k] = c
        self._corr[:k] = leg_corrections(self.gains, c, vel - self._vref, state.feet,
                                         state.touch > 0, state.xmat, self._support[:k])


def fade_weight(left: np.ndarray, fade: float) -> np.ndarray:
    """(k,) min(1, left / fade): the corrections' weight with ``left`` (k,) s of the schedule
    to go; fade > 0 s."""
    return np.minimum(1.0, np.maximum(left, 0.0) / fade)


def heading_pitch_roll(xmat: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray]:
    """cos and sin of the heading, pitch and roll (rad) of (k, 9) row-major rotation matrices
    (MuJoCo's ``xmat``): the heading is the forward (+X) axis's direction on the ground; pitch >
    0 leans that axis down, roll > 0 lifts the body's left (+Y) side (Z-Y-X angles)."""
    fx, fy = xmat[:, 0], xmat[:, 3]
    inv = 1.0 / np.sqrt(fx * fx + fy * fy)
    pitch = np.arcsin(np.clip(-xmat[:, 6], -1.0, 1.0))
    roll = np.arctan2(xmat[:, 7], xmat[:, 8])
    return fx * inv, fy * inv, pitch, roll


def leg_corrections(g: BalanceGains, com: np.ndarray, vel: np.ndarray, feet: np.ndarray,
                    touch: np.ndarray, xmat: np.ndarray, support: np.ndarray) -> np.ndarray:
    """(k, 6) corrections (rad) of [left, right hip flexion, left, right hip abduction, left,
    right ankle]. com, vel (k, 3) (vel relative to the reference); feet (k, 2, 3) left/right
    ankles; touch (k, 2) bool; xmat (k, 9) pelvis orientation; support (k, 2), the last support
    point, updated in place. The formula: the module docstring. (Written with few numpy calls:
    it runs every physics step.)"""
    stance = touch.astype(float)  # (k, 2): 1 for each standing foot
    n = stance[:, 0] + stance[:, 1]
    held = (stance[:, :, None] * feet[:, :, :2]).sum(axis=1) / np.maximum(n, 1.0)[:, None]
    np.copyto(support, held, where=(n > 0)[:, None])
    cy, sy, pitch, roll = heading_pitch_roll(xmat)
    dv = np.empty((len(com), 2, 2))  # [offset, velocity] x [x, y]
    dv[:, 0] = com[:, :2] - support
    dv[:, 1] = vel[:, :2]
    fwd = cy[:, None] * dv[:, :, 0] + sy[:, None] * dv[:, :, 1]  # (k, 2): d_fwd, v_fwd
    left = cy[:, None] * dv[:, :, 1] - sy[:, None] * dv[:, :, 0]
    # elementwise, not matmul: BLAS kernels round differently for different batch sizes
    place = g.step_d * fwd[:, :1] + g.step_v * fwd[:, 1:]  # (k, 1): foot placement forward
    push = g.ankle_d * fwd[:, :1] + g.ankle_v * fwd[:, 1:]  # (k, 1): ankle push
    place_left = g.step_d * left[:, :1] + g.step_v * left[:, 1:]
    swing = (n == 1.0)[:, None] * (1.0 - stance)  # the other leg in single support
    corr = np.empty((len(com), 6))
    corr[:, 0:2] = swing * place - stance * (g.torso * pitch)[:, None]
    corr[:, 2:4] = _SIDE * (swing * place_left + stance * (g.torso * roll)[:, None])
    corr[:, 4:6] = stance * push
    return np.clip(corr, -g.limit, g.limit, out=corr)


def corrections(g: BalanceGains, com: np.ndarray, vel: np.ndarray, feet: np.ndarray,
                touch: np.ndarray, xmat: np.ndarray, support: np.ndarray, flex: np.ndarray,
                abduct: np.ndarray, ankle: np.ndarray, n_joints: int) -> np.ndarray:
    """``leg_corrections`` scattered into (k, n_joints) at the joint indices flex, abduct,
    ankle (2,) each (left, right); zero elsewhere."""
    corr = np.zeros((len(com), n_joints))
    corr[:, np.concatenate([flex, abduct, ankle])] = leg_corrections(g, com, vel, feet, touch,
                                                                     xmat, support)
    return corr
