"""Curve math the end of a clip shares: quintic blends, a smoothing that never shrinks, turns.

Pure numpy on arrays; u is a normalized time in [0, 1], angles in rad, heights in m.
"""

from __future__ import annotations

import numpy as np


def hermite5(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quintic bases on u in [0, 1] (clipped): h_p goes 0 -> 1 with zero slope and curvature
    at both ends; h_v is 0 at both ends with slope 0 -> 1 and zero curvature at both ends."""
    u = np.clip(np.asarray(u, float), 0.0, 1.0)
    return u ** 3 * (10 - 15 * u + 6 * u * u), u ** 3 * (-4 + 7 * u - 3 * u * u)


def end_taper(n: int, half: int) -> np.ndarray:
    """(n,) weights: 0 at both ends, rising to 1 over ``half`` frames (quintic, no kink)."""
    k = np.arange(n, dtype=float)
    span = max(1, min(half, (n - 1) // 2))
    return hermite5(k / span)[0] * hermite5((n - 1 - k) / span)[0]


def envelope(dz: np.ndarray, half: int) -> np.ndarray:
    """``dz`` (F,) smoothed without shrinking it: the raises (> 0) through a moving maximum,
    the lowerings (< 0) through a moving minimum, each over +-``half`` frames, then a
    triangular filter of the same half-width (which stays within the moving extreme)."""
    n = len(dz)
    up, down = np.maximum(dz, 0.0), np.minimum(dz, 0.0)
    idx = [np.clip(np.arange(n) + d, 0, n - 1) for d in range(-half, half + 1)]
    up = np.max([up[i] for i in idx], axis=0)
    down = np.min([down[i] for i in idx], axis=0)
    w = np.array([half + 1 - abs(d) for d in range(-half, half + 1)], float)
    w /= w.sum()
    tri = (lambda a: np.sum([wi * a[i] for wi, i in zip(w, idx)], axis=0))
    return tri(up) + tri(down)


def yaw_turn(vec: np.ndarray, angle: float) -> np.ndarray:
    """``vec`` (3,) turned by ``angle`` (rad) about the vertical."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * vec[0] - s * vec[1], s * vec[0] + c * vec[1], vec[2]])


def heading_change(a: np.ndarray, b: np.ndarray) -> float:
    """The turn (rad, in (-pi, pi]) about the vertical from direction ``a`` (3,) to ``b``."""
    d = np.arctan2(b[1], b[0]) - np.arctan2(a[1], a[0])
    return float((d + np.pi) % (2 * np.pi) - np.pi)


def turned(rot: np.ndarray, forward: np.ndarray) -> np.ndarray:
    """``rot`` (3, 3) turned by the smallest rotation that takes its x axis onto ``forward``."""
    x = rot[:, 0]
    axis = np.cross(x, forward)
    sin, cos = np.linalg.norm(axis), float(x @ forward)
    if sin < 1e-12:
        return rot
    k = axis / sin
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return (np.eye(3) + sin * K + (1 - cos) * K @ K) @ rot
