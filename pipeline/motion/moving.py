"""Is a transition out of (or into) a moving clip? And what it then gets by default (issue 13).

A state *moves* when the mean horizontal speed of its bones (the state's body velocities,
``pipeline.clips.state_at``, m/s) exceeds ``MOVING_SPEED``: a walk at 1.2 m/s moves (about 1.2),
an in-place walk cycle too (its legs swing, about 0.5), a standing or crouching pose or an idle
clip does not (below 0.01). A transition moves when its source or its target state does.

Manifests default ``balance``, ``guess``, ``sigma.J``, ``sigma.P`` and ``sigma.S`` to
``"auto"``: for a moving transition ``MOVING_DEFAULTS`` (the balance layer on, the crossfade
guess, sigma_J = 1000 m/s^3, sigma_P = 0.05 m, the foot-slip goal at sigma_S = 0.3 m/s), for a
still one the thesis's method (no layer, the thesis's guess, sigma_J = 100, sigma_P = 0.2, no
foot-slip goal). A transition *into* a moving state (crouch -> walk) keeps sigma_P = 0.2 and no
foot-slip goal (``INTO_MOTION_DEFAULTS``; the foot-slip goal was measured only out of motion):
entering a walk the velocity goal matters as much as the pose,
and at 0.05 m stand -> walk cut early in the pose with the body still slow (a velocity jump
into the walk of 1.1-1.2 m/s against 0.7-0.8 at 0.2). Why sigma_P moves for the others: at 0.2
m the best clips of RobotExpressive's walk -> idle stop at their first allowed frame with the
pose 0.15 m off the goal (bringing the feet in takes a step, whose velocity and jerk cost more
than the pose gains); at 0.05 m the pose goal wins (0.05-0.06 m; walk -> stand and the CMU walk
improve too, docs/moving.md). Measured on walk ->
crouch (docs/moving.md): without the layer and the crossfade guess every best clip falls; with
them 3 of 3 stay up. sigma_J = 100 is calibrated on stand -> crouch; one simulated footstep's
contact impacts alone make mu_J about 1e5-1e6 (m/s^3)^2, so at 100 every transition with a step
scores below the hard cut (e^-30 of its pose fitness). Why the foot-slip goal out of motion: at
sigma_P = 0.05 the best clips of walk -> crouch slid to a stop (0.84 m/s of simulated foot
sliding, 0.74 of the crossfade's) and landed harder (7-13 mm into the ground); with sigma_S =
0.3 m/s (bench quality, 4000 samples, 3 seeds) walk -> crouch met every shipping target
(sliding 0.25 of the crossfade's, 4.9 mm), the CMU walk -> crouch slid 0.13 of the crossfade's
at 3.8 mm (was 7.7), the robot's walk -> idle 0.04 (was 0.38), walk -> stand entered the stand
at 0.09 m/s (was 1.49) but slid 0.45 of the crossfade's (was 0.30; README, docs/moving.md).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from pipeline.motion.balance import BalanceGains
from pipeline.motion.guesses import CrossfadeGuess

MOVING_SPEED = 0.25  # m/s, mean horizontal bone speed
MOVING_SIGMA_J = 1000.0  # m/s^3
STILL_SIGMA_J = 100.0  # m/s^3: the core default (Sigmas.J)
MOVING_SIGMA_P = 0.05  # m
STILL_SIGMA_P = 0.2  # m: the core default (Sigmas.P)
MOVING_SIGMA_S = 0.3  # m/s: the foot-slip goal out of motion into a still target


@dataclass(frozen=True)
class MotionDefaults:
    """What "auto" resolves to: layer gains (None = off), guess (None = thesis), sigma_J
    (m/s^3), sigma_P (m), sigma_S (m/s; inf = the foot-slip goal off)."""

    balance: BalanceGains | None
    guess: CrossfadeGuess | None
    sigma_J: float
    sigma_P: float
    sigma_S: float = math.inf


MOVING_DEFAULTS = MotionDefaults(BalanceGains(), CrossfadeGuess(), MOVING_SIGMA_J,
                                 MOVING_SIGMA_P, MOVING_SIGMA_S)
INTO_MOTION_DEFAULTS = MotionDefaults(BalanceGains(), CrossfadeGuess(), MOVING_SIGMA_J,
                                      STILL_SIGMA_P)
STILL_DEFAULTS = MotionDefaults(None, None, STILL_SIGMA_J, STILL_SIGMA_P)


def choose(source_moves: bool, target_moves: bool) -> MotionDefaults:
    """The defaults of a transition whose source / target state moves (or not)."""
    if target_moves:
        return INTO_MOTION_DEFAULTS
    return MOVING_DEFAULTS if source_moves else STILL_DEFAULTS


@functools.lru_cache(maxsize=128)
def state_speed(rig: str, clip: str, at: float, bone_map: tuple[tuple[str, str], ...],
                window: float) -> float:
    """Mean horizontal bone speed (m/s) of a clip's state at ``at`` (s)."""
    from pipeline.clips import load_clip, state_at

    c = load_clip(clip, rig=rig, bone_map=dict(bone_map) or None)
    s = state_at(c, min(max(at, 0.0), c.duration), _kinematics(rig), window=window)
    return float(np.linalg.norm(s.body_vel[:, :2], axis=1).mean())


@functools.lru_cache(maxsize=4)
def _kinematics(rig: str):
    from pipeline.clips import Kinematics
    from pipeline.motion.scene import build_model
    from pipeline.rig import load_rig

    return Kinematics(load_rig(rig), build_model(rig))


def state_moves(spec, state) -> bool:
    """True when one of the spec's clip states moves (``MOVING_SPEED``)."""
    return state_speed(spec.rig, state.clip, state.at, state.bone_map,
                       spec.velocity_window) > MOVING_SPEED


def transition_moves(spec) -> bool:
    """True when the spec's source or target state moves (``MOVING_SPEED``)."""
    return state_moves(spec, spec.source) or state_moves(spec, spec.target)


def defaults_for(spec) -> MotionDefaults:
    return choose(state_moves(spec, spec.source), state_moves(spec, spec.target))
