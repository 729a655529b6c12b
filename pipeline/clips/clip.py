"""The ``Clip`` type: a keyframed animation on a rig, sampled at any time (docs/design.md#states).

Frames hold MuJoCo generalized positions of the rig: root position (m, world, Z up), root
rotation (unit quaternion w, x, y, z) and the J hinge angles (rad) in the rig's joint order.
Between frames, positions and angles are interpolated linearly and the root rotation by slerp.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipeline.errors import ClipError
from pipeline.limits import MAX_CLIP_BYTES, MAX_CLIP_FRAMES, MAX_CLIP_SECONDS, over


def check_file_size(path, *, field: str = "file") -> None:
    """ClipError when the file at ``path`` is larger than ``MAX_CLIP_BYTES`` (read whole)."""
    from pathlib import Path

    try:
        size = Path(path).stat().st_size
    except OSError:
        return  # the reader reports a missing or unreadable file in its own words
    if size > MAX_CLIP_BYTES:
        raise ClipError(over(size, MAX_CLIP_BYTES, "bytes for a clip file"), source=str(path),
                        field=field)


def check_extent(duration: float, frames: int, *, source: str, field: str) -> None:
    """ClipError when a clip is longer than ``MAX_CLIP_SECONDS`` or has more than
    ``MAX_CLIP_FRAMES`` frames (checked before the frames are made)."""
    if not np.isfinite(duration) or duration > MAX_CLIP_SECONDS:
        raise ClipError(f"the clip lasts {duration:,.6g} s, above the limit of "
                        f"{MAX_CLIP_SECONDS:g} s", source=source, field=field)
    if frames > MAX_CLIP_FRAMES:
        raise ClipError(f"the clip has {frames:,} frames, above the limit of "
                        f"{MAX_CLIP_FRAMES:,}", source=source, field=field)


def quat_slerp(q0: np.ndarray, q1: np.ndarray, u: float) -> np.ndarray:
    """Shortest-arc spherical interpolation between unit quaternions (w, x, y, z)."""
    dot = float(np.dot(q0, q1))
    if dot < 0.0:
        q1, dot = -q1, -dot
    if dot > 0.9995:
        q = q0 + u * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = np.arccos(min(dot, 1.0))
    s = np.sin(theta)
    return (np.sin((1 - u) * theta) * q0 + np.sin(u * theta) * q1) / s


@dataclass(frozen=True, eq=False)
class Clip:
    """A clip on ``rig``: ``qpos`` (F, 7 + J) sampled at ``fps`` Hz, F >= 1.

    ``source`` says where it came from (a file path or ``builtin:stand``), ``notes`` carries
    import reports (e.g. how much retargeting clamped) for ``clip-info``.
    """

    name: str
    rig: str
    fps: float
    qpos: np.ndarray
    source: str = ""
    notes: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        q = np.array(self.qpos, dtype=float)
        where = self.source or self.name
        if q.ndim != 2 or q.shape[0] < 1 or q.shape[1] < 8:
            raise ClipError(f"expected frames of shape (F, 7 + J), got {q.shape}", source=where,
                            field="frames")
        if not np.all(np.isfinite(q)):
            frame = int(np.argwhere(~np.isfinite(q))[0, 0])
            raise ClipError(f"non-finite value (NaN or inf) in frame {frame}", source=where,
                            field="frames")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise ClipError(f"frame rate must be > 0, got {self.fps}", source=where, field="fps")
        norms = np.linalg.norm(q[:, 3:7], axis=1)
        if np.any(norms < 1e-9):
            raise ClipError("root rotation quaternion of zero length", source=where, field="frames")
        q[:, 3:7] /= norms[:, None]
        q.setflags(write=False)
        object.__setattr__(self, "qpos", q)

    @property
    def n_frames(self) -> int:
        return self.qpos.shape[0]

    @property
    def duration(self) -> float:
        """Time of the last frame (s); a one-frame clip lasts 0 s."""
        return (self.n_frames - 1) / self.fps

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.n_frames) / self.fps

    def check_time(self, t: float, *, field_name: str = "at") -> None:
        if not (np.isfinite(t) and -1e-9 <= t <= self.duration + 1e-9):
            raise ClipError(f"time {t} s is outside the clip [0, {self.duration:g}] s",
                            source=self.source or self.name, field=field_name)

    def sample(self, t: float) -> np.ndarray:
        """Generalized positions (7 + J,) at time ``t`` (s) in [0, duration]."""
        self.check_time(t)
        x = min(max(t * self.fps, 0.0), self.n_frames - 1.0)
        i = min(int(np.floor(x)), self.n_frames - 2) if self.n_frames > 1 else 0
        if self.n_frames == 1:
            return self.qpos[0].copy()
        u = x - i
        a, b = self.qpos[i], self.qpos[i + 1]
        out = a + u * (b - a)
        out[3:7] = quat_slerp(a[3:7], b[3:7], u)
        return out

    def resampled(self, fps: float) -> "Clip":
        """The same motion sampled at ``fps`` Hz (the last frame kept at the clip's end)."""
        n = int(np.floor(self.duration * fps + 1e-9)) + 1
        times = np.minimum(np.arange(n) / fps, self.duration)
        frames = np.array([self.sample(t) for t in times])
        return Clip(self.name, self.rig, fps, frames, self.source, dict(self.notes))
