"""Motion-quality metrics of a clip, the same for the physics clip and the crossfade
(``docs/report.md``, "Motion metrics").

Pure functions on arrays (no MuJoCo, no files); ``pipeline.quality.kinematics`` turns a clip
into the arrays. Conventions: world frame, Z up, metres, seconds; ``fps`` is the clip's frame
rate (Hz).

- foot sliding (m/s): how fast the part of a foot that rests on the ground moves horizontally.
  For every foot and every frame interval in which at least one of the foot's box corners is
  within ``CONTACT_HEIGHT`` (2 cm, ``pipeline.clipend.contact``) of the ground at both ends,
  the speed is the smallest horizontal speed among those corners (a foot rolling over its toe
  edge pivots on a corner that does not move, so rolling is not sliding); the metric is the
  mean over all such intervals.
- ground penetration (m): the largest depth below z = 0 reached by any geometry of the body.
- self-penetration (m): the largest depth to which two body parts that are not joined (not the
  same body, not parent and child) pass into each other (``pipeline.quality.selfcontact``).
- end-pose error (m): mean over bones of |(p_j - p_root) - (e_j - e_root)| at the last frame:
  the pose shape, as the pose goal measures it (eq. 8.4, unweighted, not squared).
- velocity jump at a seam (m/s): mean over bones of |v_after - v_before|, each a one-frame
  difference on its own side of the seam, so a constant position offset does not count.
- mean squared jerk ((m/s^3)^2): third finite difference of the bone positions, |.|^2 averaged
  over frames and bones (the clip's own frames only).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from pipeline.clipend.contact import CONTACT_HEIGHT


def foot_sliding(foot_points: np.ndarray, fps: float,
                 contact_height: float = CONTACT_HEIGHT) -> float:
    """Mean horizontal sliding speed (m/s) of grounded feet; NaN if no foot is ever grounded.

    foot_points: (F, n_feet, P, 3) world positions of each foot's box corners per frame.
    """
    speed, grounded = sliding_speeds(foot_points, fps, contact_height)
    if speed.shape[0] < 1 or not grounded.any():
        return math.nan
    return float(speed[grounded].mean())


def sliding_speeds(foot_points: np.ndarray, fps: float,
                   contact_height: float = CONTACT_HEIGHT) -> tuple[np.ndarray, np.ndarray]:
    """Per frame interval and foot (F - 1, n_feet): the sliding speed (m/s, the slowest of the
    corners grounded at both ends; inf where none is) and whether the foot is grounded.

    foot_points: (F, n_feet, P, 3) world positions of each foot's box corners per frame.
    """
    p = np.asarray(foot_points, dtype=float)
    if p.ndim != 4 or p.shape[-1] != 3:
        raise ValueError(f"expected foot points of shape (F, feet, P, 3), got {p.shape}")
    low = p[..., 2] <= contact_height  # (F, feet, P)
    both = low[:-1] & low[1:]  # (F-1, feet, P): corner grounded at both ends
    speed = np.linalg.norm(np.diff(p[..., :2], axis=0), axis=-1) * fps  # (F-1, feet, P)
    speed = np.where(both, speed, np.inf)
    return speed.min(axis=-1, initial=np.inf), both.any(axis=-1)


def ground_penetration(lowest_z: np.ndarray) -> float:
    """Largest depth (m, >= 0) below the ground of ``lowest_z`` (F,): each frame's lowest point."""
    z = np.asarray(lowest_z, dtype=float)
    return float(max(0.0, -z.min())) if z.size else math.nan


def end_pose_error(body_pos: np.ndarray, goal_body_pos: np.ndarray) -> float:
    """Mean root-relative bone position error (m) between two poses, each (B, 3), root first."""
    a, b = np.asarray(body_pos, float), np.asarray(goal_body_pos, float)
    rel = (a - a[0]) - (b - b[0])
    return float(np.linalg.norm(rel, axis=-1).mean())


def seam_velocity_jump(before: np.ndarray, after: np.ndarray, fps: float) -> float:
    """Mean bone velocity change (m/s) across a seam.

    before: (2, B, 3) the last two frames before the seam; after: (2, B, 3) the first two after.
    """
    before, after = np.asarray(before, float), np.asarray(after, float)
    v0 = (before[1] - before[0]) * fps
    v1 = (after[1] - after[0]) * fps
    return float(np.linalg.norm(v1 - v0, axis=-1).mean())


def mean_squared_jerk(body_pos: np.ndarray, fps: float) -> float:
    """Mean over frames and bones of |d^3 p / dt^3|^2 ((m/s^3)^2); NaN for fewer than 4 frames.

    body_pos: (F, B, 3).
    """
    p = np.asarray(body_pos, dtype=float)
    if p.shape[0] < 4:
        return math.nan
    return float(np.mean(squared_jerk(p, fps)))


def squared_jerk(body_pos: np.ndarray, fps: float) -> np.ndarray:
    """(F - 3, B) |d^3 p / dt^3|^2 ((m/s^3)^2) per frame (the third difference over frames
    k..k+3) and bone; body_pos: (F, B, 3)."""
    jerk = np.diff(np.asarray(body_pos, dtype=float), n=3, axis=0) * fps ** 3
    return np.sum(jerk ** 2, axis=-1)


@dataclass(frozen=True)
class ClipMetrics:
    """All metrics of one clip (units in the module docstring); NaN = not measurable."""

    foot_sliding: float
    ground_penetration: float
    end_pose_error: float
    seam_in: float
    seam_out: float
    jerk: float
    self_penetration: float = math.nan

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


# (attribute, label, unit, format) for tables, in display order; lower is better for all.
METRIC_ROWS: tuple[tuple[str, str, str, str], ...] = (
    ("foot_sliding", "Foot sliding", "m/s", "{:.3f}"),
    ("ground_penetration", "Ground penetration", "m", "{:.3f}"),
    ("self_penetration", "Self-penetration", "m", "{:.3f}"),
    ("end_pose_error", "End-pose error", "m", "{:.3f}"),
    ("seam_in", "Velocity jump, source → clip", "m/s", "{:.2f}"),
    ("seam_out", "Velocity jump, clip → target", "m/s", "{:.2f}"),
    ("jerk", "Mean squared jerk", "(m/s³)²", "{:.3g}"),
)


def clip_metrics(*, body_pos: np.ndarray, foot_points: np.ndarray, lowest_z: np.ndarray,
                 fps: float, end_body_pos: np.ndarray, goal_body_pos: np.ndarray,
                 before: np.ndarray, after: np.ndarray,
                 self_depth: np.ndarray | None = None) -> ClipMetrics:
    """Every metric of a clip from its kinematics.

    body_pos (F, B, 3); foot_points (F, feet, P, 3); lowest_z (F,); end_body_pos (B, 3) the pose
    measured for the end-pose error; goal_body_pos (B, 3); before (2, B, 3) the source's last two
    frames before the clip; after (2, B, 3) the target's first two frames after it; self_depth
    (F,) each frame's deepest self-overlap (m; None: not measured, NaN). A one-frame
    clip is a cut: both seams measure the source's velocity against the target's.
    """
    body_pos = np.asarray(body_pos, float)
    if len(body_pos) >= 2:
        first, last = body_pos[:2], body_pos[-2:]
    else:
        first, last = np.asarray(after, float), np.asarray(before, float)
    return ClipMetrics(
        foot_sliding=foot_sliding(foot_points, fps),
        ground_penetration=ground_penetration(lowest_z),
        end_pose_error=end_pose_error(end_body_pos, goal_body_pos),
        seam_in=seam_velocity_jump(before, first, fps),
        seam_out=seam_velocity_jump(last, after, fps),
        jerk=mean_squared_jerk(body_pos, fps),
        self_penetration=(float(np.max(self_depth)) if self_depth is not None
                          and np.size(self_depth) else math.nan),
    )
