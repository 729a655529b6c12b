"""The goals and the fitness of a simulated trajectory (thesis 8.3, docs/design.md#goals).

Every formula is a small pure function on arrays so it can be tested against hand-computed
values. Shapes: F frames, B bone bodies; positions in m, velocities in m/s, times in s.

Jerk units. mu_J is the mean squared jerk in (m/s^3)^2 divided by ``JERK_UNIT`` squared, with
``JERK_UNIT = 1 m/s^3``, i.e. plain SI. With the 60 Hz goal frames and the thesis's boundary
frames (source 0.1 s before the leave time, target 0.1 s after the enter time) the initial guess
of the quickstart stand -> crouch transition has an RMS jerk of a few tens of m/s^3, so the
thesis's sweep sJ = 200 -> 20 goes from "jerk barely matters" (factor > 0.9) to "jerk
dominates" (factor < 0.5); ``tests/motion/test_goals.py`` checks that calibration.
"""

from __future__ import annotations

import numpy as np

JERK_UNIT = 1.0  # m/s^3


def pose_error(rel_pos: np.ndarray, goal_rel: np.ndarray, k: np.ndarray) -> np.ndarray:
    """mu_P per frame (eq. 8.4): sum_j k_j |p_i(j) - e(j)|^2 / sum_j k_j.

    rel_pos (F, B, 3): body positions relative to the root; goal_rel (B, 3); k (B,).
    """
    d2 = np.sum((rel_pos - goal_rel) ** 2, axis=-1)
    return d2 @ k / k.sum()


def root_error(root: np.ndarray, goal_root: np.ndarray) -> np.ndarray:
    """mu_R per frame (eq. 8.5): |r_i - g|^2. root (F, 3), goal_root (3,)."""
    return np.sum((root - goal_root) ** 2, axis=-1)


def velocity_error(vel: np.ndarray, goal_vel: np.ndarray, k: np.ndarray) -> np.ndarray:
    """mu_V per frame: eq. 8.4 with world linear velocities. vel (F, B, 3), goal_vel (B, 3)."""
    return pose_error(vel, goal_vel, k)


def pose_fitness(mu_p: np.ndarray, mu_r: np.ndarray, mu_v: np.ndarray, s_p: float, s_r: float,
                 s_v: float) -> np.ndarray:
    """f_E per frame (eq. 8.6); an infinite sigma switches its goal off."""
    return np.exp(-0.5 * (mu_p / s_p ** 2 + mu_r / s_r ** 2 + mu_v / s_v ** 2))


def cut_index(f_e: np.ndarray, first: int = 0) -> int:
    """i_max = argmax_{i >= first} f_E(i) (eq. 8.7 for first = 0); the first frame among ties.

    f_e (F,) with F > first."""
    if first == 0:
        return int(np.argmax(f_e))
    return first + int(np.argmax(f_e[first:]))


def first_cut_frame(times: np.ndarray, min_duration: float) -> int:
    """The first frame a cut may fall on: the first with t >= min_duration (s).

    times (F,) s, increasing. Frame times are multiples of the frame step, so t is compared
    with a 1 ns tolerance (18 / 60 Hz may round below 0.3). F when every frame is earlier."""
    if min_duration <= 0:
        return 0
    return int(np.searchsorted(times, min_duration - 1e-9, side="left"))


def jerk_error(vel: np.ndarray, times: np.ndarray) -> float:
    """mu_J (eq. 8.9-8.10) on a velocity sequence with its boundary frames included.

    vel (N, B, 3) holds the frame before the first simulated one, the simulated frames up to
    the cut, and the frame after it; times (N,) their times (s). The second difference uses the
    actual spacing, so it is eq. 8.9's (v_{i-1} - 2 v_i + v_{i+1}) / dt^2 on uniform frames and
    stays a derivative across the 0.1 s boundary gaps. Mean over the N - 2 interior frames and
    the bodies of |jerk|^2, in JERK_UNIT^2.
    """
    if len(times) < 3:
        return 0.0
    h1 = np.diff(times)[:-1][:, None, None]
    h2 = np.diff(times)[1:][:, None, None]
    d1 = (vel[1:-1] - vel[:-2]) / h1
    d2 = (vel[2:] - vel[1:-1]) / h2
    jerk = 2.0 * (d2 - d1) / (h1 + h2) / JERK_UNIT
    return float(np.mean(np.sum(jerk ** 2, axis=-1)))


def collision_error(head_touch: np.ndarray, chest_touch: np.ndarray, m_h: float,
                    m_c: float) -> float:
    """mu_D = e_h + e_c (eq. 8.11-8.13) from per-frame touch flags up to and including i_max."""
    return (m_h if np.any(head_touch) else 0.0) + (m_c if np.any(chest_touch) else 0.0)


def foot_slip(foot_vel: np.ndarray, grounded: np.ndarray) -> float:
    """mu_S (optional goal, docs/design.md#optional-goals): mean squared horizontal speed ((m/s)^2)
    of the feet while they touch the ground, over the cut trajectory; 0 if no foot ever touches it.

    foot_vel (F, n_feet, 3): world linear velocities of the foot bodies (their origin is the
    ankle, so a foot rolling over its toe counts a little too); grounded (F, n_feet) bool: the
    foot touched the ground since the previous frame.
    """
    v2 = np.sum(np.asarray(foot_vel, float)[..., :2] ** 2, axis=-1)
    g = np.asarray(grounded, bool)
    return float(v2[g].mean()) if g.any() else 0.0


def optional_factor(mu: float, sigma: float) -> float:
    """exp(-1/2 mu / sigma^2): an optional goal's factor on the total fitness (1 when off)."""
    return float(np.exp(-0.5 * mu / sigma ** 2)) if np.isfinite(sigma) else 1.0


def total_fitness(f_emax: float, mu_j: float, mu_d: float, s_j: float, s_d: float) -> float:
    """f = f_Emax exp(-1/2 (mu_J / sJ^2 + mu_D / sD^2)) (eq. 8.14)."""
    return float(f_emax * np.exp(-0.5 * (mu_j / s_j ** 2 + mu_d / s_d ** 2)))
