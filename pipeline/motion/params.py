"""Trajectory parameters (thesis 8.1 and 8.4, docs/design.md#controls): the unit box <-> physical
controls.

The optimizer sees x in [0, 1]^D, D = 34 K. Control point k (k = 1..K) holds, in this order,

- its duration d_k in [0, MAX_DURATION] s since the previous knot (0 drops the point),
- 30 target hinge angles inside the joint limits (rad),
- 3 torque limits (arms, legs, other) in [0, torque_max] N m.

Knot 0 is the start pose at t = 0 (its torque limits are control point 1's). Targets and limits
between knots follow a C1 cubic spline (PCHIP, Fritsch-Carlson: shape preserving, so values stay
inside the joint and torque limits between knots; implemented here in numpy because it runs once
per evaluation on the hot path, and tested against scipy's ``PchipInterpolator``); a knot at the same time as the previous kept knot is
dropped, which is how zero durations remove points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pipeline.errors import ConfigError

MAX_DURATION = 0.5  # s per control point (thesis 8.1)
GUESS_DURATION = 0.25  # s: half the maximum (thesis 8.4)
LOOKAHEAD = 0.1  # s: the second and second-last control points continue the clips' motion


@dataclass(frozen=True)
class Controls:
    """Decoded control points. durations (K,) s; targets (K, J) rad; limits (K, G) N m."""

    durations: np.ndarray
    targets: np.ndarray
    limits: np.ndarray

    @property
    def total_time(self) -> float:
        return float(self.durations.sum())


class ParameterSpace:
    """The map between [0, 1]^D and ``Controls`` for K control points on a rig.

    joint_range: (J, 2) rad; n_groups: torque groups G; torque_max: N m.
    """

    def __init__(self, control_points: int, joint_range: np.ndarray, n_groups: int,
                 torque_max: float):
        if int(control_points) != control_points or control_points < 1:
            raise ConfigError(f"K must be an integer >= 1, got {control_points!r}",
                              field="control_points")
        self.K = int(control_points)
        self.lo, self.hi = joint_range[:, 0].copy(), joint_range[:, 1].copy()
        self.J, self.G = len(self.lo), int(n_groups)
        self.torque_max = float(torque_max)
        self.per_point = 1 + self.J + self.G

    @property
    def dim(self) -> int:
        return self.K * self.per_point

    def decode(self, x: np.ndarray) -> Controls:
        """Physical controls for x in [0, 1]^D."""
        u = np.asarray(x, dtype=float).reshape(self.K, self.per_point)
        return Controls(durations=MAX_DURATION * u[:, 0],
                        targets=self.lo + u[:, 1:1 + self.J] * (self.hi - self.lo),
                        limits=self.torque_max * u[:, 1 + self.J:])

    def encode(self, controls: Controls) -> np.ndarray:
        """x in [0, 1]^D for physical controls (clipped into the box)."""
        u = np.empty((self.K, self.per_point))
        u[:, 0] = controls.durations / MAX_DURATION
        u[:, 1:1 + self.J] = (controls.targets - self.lo) / (self.hi - self.lo)
        u[:, 1 + self.J:] = controls.limits / self.torque_max
        return np.clip(u, 0.0, 1.0).ravel()

    def initial_guess(self, start_angles: np.ndarray, start_vel: np.ndarray,
                      end_angles: np.ndarray, end_vel: np.ndarray) -> np.ndarray:
        """The thesis's initial guess (8.4) as x; angles (J,) rad, velocities (J,) rad/s.

        Durations 0.25 s; targets linear from the start to the end pose; the second control
        point (knot 0, the start pose, being the first, so the first optimized point)
        continues the source motion for 0.1 s and the second-last one anticipates the
        target's (end angles - end velocities * 0.1 s); the last is the end pose; torque limits
        mid-range.
        """
        K = self.K
        frac = np.arange(1, K + 1)[:, None] / K
        targets = start_angles + frac * (end_angles - start_angles)
        if K >= 3:
            targets[K - 2] = end_angles - end_vel * LOOKAHEAD
        if K >= 2:
            targets[0] = start_angles + start_vel * LOOKAHEAD
        targets[K - 1] = end_angles
        controls = Controls(np.full(K, GUESS_DURATION), np.clip(targets, self.lo, self.hi),
                            np.full((K, self.G), 0.5 * self.torque_max))
        return self.encode(controls)


def knots(controls: Controls, start_angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Knot times (n,) and values (n, J + G) with zero-duration points dropped.

    Knot 0 is the start pose with control point 1's torque limits.
    """
    times = np.concatenate([[0.0], np.cumsum(controls.durations)])
    start = np.concatenate([start_angles, controls.limits[0]])
    values = np.vstack([start, np.hstack([controls.targets, controls.limits])])
    keep = np.concatenate([[True], np.diff(times) > 1e-9])
    return times[keep], values[keep]


def control_curve(times: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The C1 (PCHIP) spline through the knots, evaluated at ``at`` (n_at,) -> (n_at, J + G).

    Constant before the first and after the last knot; one knot gives a constant.
    """
    at = np.clip(at, times[0], times[-1])
    if len(times) == 1:
        return np.repeat(values, len(at), axis=0)
    if len(times) == 2:  # PCHIP needs 2 points; that is a line
        u = ((at - times[0]) / (times[1] - times[0]))[:, None]
        return values[0] + u * (values[1] - values[0])
    return pchip(times, values, at)


def _pchip_slopes(h: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Fritsch-Carlson slopes at the knots (the same rule as scipy's PchipInterpolator).

    h (n-1,) knot spacings, delta (n-1, C) secant slopes -> (n, C) slopes.
    """
    n = len(h) + 1
    m = np.zeros((n, delta.shape[1]))
    w1 = 2 * h[1:] + h[:-1]
    w2 = h[1:] + 2 * h[:-1]
    d0, d1 = delta[:-1], delta[1:]
    same = (np.sign(d0) * np.sign(d1)) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        harm = (w1 + w2)[:, None] / (w1[:, None] / d0 + w2[:, None] / d1)
    m[1:-1] = np.where(same, harm, 0.0)
    m[0] = _pchip_end(h[0], h[1], delta[0], delta[1])
    m[-1] = _pchip_end(h[-1], h[-2], delta[-1], delta[-2])
    return m


def _pchip_end(h0, h1, d0, d1) -> np.ndarray:
    """One-sided three-point end slope, shape-preserving (scipy's ``_edge_case``)."""
    d = ((2 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
    d = np.where(np.sign(d) != np.sign(d0), 0.0, d)
    return np.where((np.sign(d0) != np.sign(d1)) & (np.abs(d) > np.abs(3 * d0)), 3 * d0, d)


def pchip(times: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Evaluate the PCHIP spline through (times (n >= 3,), values (n, C)) at ``at`` inside
    [times[0], times[-1]]: cubic Hermite pieces with Fritsch-Carlson slopes, C1, and within
    the range of the neighbouring knot values on every piece."""
    h = np.diff(times)
    delta = np.diff(values, axis=0) / h[:, None]
    m = _pchip_slopes(h, delta)
    # per piece, the cubic in s = t - t_k: y_k + m_k s + c2 s^2 + c3 s^3 (Hermite form expanded)
    hk = h[:, None]
    c2 = (3 * delta - 2 * m[:-1] - m[1:]) / hk
    c3 = (m[:-1] + m[1:] - 2 * delta) / hk ** 2
    i = np.clip(np.searchsorted(times, at, side="right") - 1, 0, len(h) - 1)
    s = (at - times[i])[:, None]
    return values[i] + s * (m[i] + s * (c2[i] + s * c3[i]))
