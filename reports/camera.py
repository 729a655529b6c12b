"""Fixed cameras for a transition's pictures, shared by the MuJoCo renderer and the skeleton.

Views are relative to the character's heading at the leave time h (the character faces +X
when h = 0): ``side`` looks from the character's right (MuJoCo azimuth h + 90 deg, the motion
goes left to right), ``front`` looks at its face (azimuth h + 180 deg). One camera per view
frames every frame of every clip of the transition (physics, crossfade and their context), so
positions compare across frames and across clips. MuJoCo's free-camera convention: forward =
(cos el cos az, cos el sin az, sin el), the camera sits at lookat - distance * forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FOVY_DEG = 45.0  # MuJoCo's default vertical field of view
ELEVATION_DEG = -8.0
MARGIN_M = 0.25
VIEWS = ("side", "front")


@dataclass(frozen=True)
class Camera:
    """A free camera: lookat (3,) m, distance m, azimuth and elevation in degrees."""

    lookat: tuple[float, float, float]
    distance: float
    azimuth: float
    elevation: float = ELEVATION_DEG

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(forward, right, up) unit vectors in the world."""
        az, el = math.radians(self.azimuth), math.radians(self.elevation)
        fwd = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        right = np.cross(fwd, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        return fwd, right, np.cross(right, fwd)

    @property
    def position(self) -> np.ndarray:
        return np.asarray(self.lookat) - self.distance * self.axes()[0]

    def project(self, points: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (..., 2) (x right, y down) and depth (...,) m of world points."""
        fwd, right, up = self.axes()
        rel = np.asarray(points, float) - self.position
        depth = np.maximum(rel @ fwd, 1e-6)
        f = (height / 2) / math.tan(math.radians(FOVY_DEG) / 2)
        px = width / 2 + f * (rel @ right) / depth
        py = height / 2 - f * (rel @ up) / depth
        return np.stack([px, py], axis=-1), depth


def view_azimuth(view: str, heading_rad: float) -> float:
    """MuJoCo azimuth (deg) of ``view`` for a character heading (rad)."""
    offset = {"side": 90.0, "front": 180.0}[view]
    return math.degrees(heading_rad) + offset


def frame_view(view: str, heading_rad: float, points: np.ndarray, width: int,
               height: int) -> Camera:
    """The camera of ``view`` that keeps every world point (N, 3) in a width x height frame."""
    pts = np.asarray(points, float).reshape(-1, 3)
    az = view_azimuth(view, heading_rad)
    probe = Camera((0.0, 0.0, 0.0), 1.0, az)
    fwd, right, _ = probe.axes()
    flat_fwd = np.array([fwd[0], fwd[1], 0.0]) / max(np.hypot(fwd[0], fwd[1]), 1e-9)
    r, d = pts @ right, pts @ flat_fwd
    z_lo, z_hi = min(0.0, pts[:, 2].min()) - 0.05, pts[:, 2].max() + 0.2
    centre = right * (r.min() + r.max()) / 2 + flat_fwd * (d.min() + d.max()) / 2
    lookat = (float(centre[0]), float(centre[1]), float((z_lo + z_hi) / 2))
    t = math.tan(math.radians(FOVY_DEG) / 2)
    half_w = (r.max() - r.min()) / 2 + MARGIN_M
    half_h = (z_hi - z_lo) / 2 + MARGIN_M * 0.5
    dist = max(half_h / t, half_w / (t * width / height)) + (d.max() - d.min()) / 2
    return Camera(lookat, float(dist), az)
