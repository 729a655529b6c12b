"""The fallback picture when no OpenGL is available: a skeleton drawn with matplotlib.

Bones are lines from each bone's parent joint to its own joint (the body origins MuJoCo's
kinematics gives), the head a disc above the neck, the feet their box outlines, over a floor
with a 0.5 m grid; projected with the same perspective camera the MuJoCo renderer uses
(``reports.camera``), so both kinds of frames are framed identically. Colours follow the
rendered frames: left limbs blue, right limbs orange.
"""

from __future__ import annotations

import numpy as np

from reports.camera import Camera
from pipeline.quality.kinematics import ClipKinematics

SKY, FLOOR, GRID_LINE = "#eef2f7", "#e2e4e0", "#c9ccc8"
LEFT, RIGHT, TRUNK, FOOT = "#5a7fc4", "#e8894f", "#8a8580", "#3a3f4a"
HEAD_RADIUS_M = 0.105
HEAD_LIFT_M = 0.13


def bone_colors(bone_names: list[str]) -> list[str]:
    return [LEFT if n.startswith("Left") else RIGHT if n.startswith("Right") else TRUNK
            for n in bone_names]


def draw_frames(kin: ClipKinematics, bone_names: list[str], head: int, camera: Camera,
                width: int, height: int) -> np.ndarray:
    """(F, height, width, 3) uint8 skeleton frames of ``kin``'s frames; ``head``: the head
    bone's index in ``bone_names``."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=(width / 100, height / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    colors = bone_colors(bone_names)
    frames = []
    for i in range(len(kin.body_pos)):
        ax.clear()
        _setup(ax, camera, width, height)
        _draw_body(ax, kin, i, head, camera, width, height, colors)
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        frames.append(rgba[..., :3].copy())
    return np.array(frames, dtype=np.uint8)


def _setup(ax, camera: Camera, width: int, height: int) -> None:
    ax.set_xlim(0, width)
    ax.set_ylim(height, 0)
    ax.axis("off")
    ax.set_facecolor(SKY)
    ax.add_patch(_rect(0, 0, width, height, SKY))
    fwd = camera.axes()[0]
    flat = np.array([fwd[0], fwd[1], 0.0]) / max(np.hypot(fwd[0], fwd[1]), 1e-9)
    far = np.asarray(camera.lookat) * [1, 1, 0] + 200.0 * flat
    (_, horizon), _ = camera.project(far, width, height)
    horizon = float(np.clip(horizon, 0, height))
    ax.add_patch(_rect(0, horizon, width, height - horizon, FLOOR))
    cx, cy = camera.lookat[0], camera.lookat[1]
    ticks = np.arange(-4.0, 4.01, 0.5)
    s = np.linspace(-4.0, 4.0, 80)
    for t in ticks:
        for line in (np.stack([cx + t + 0 * s, cy + s, 0 * s], 1),
                     np.stack([cx + s, cy + t + 0 * s, 0 * s], 1)):
            px, depth = camera.project(line, width, height)
            px = np.where((depth > 0.3)[:, None], px, np.nan)
            ax.plot(px[:, 0], px[:, 1], color=GRID_LINE, lw=0.6, zorder=1)


def _rect(x, y, w, h, color):
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, h, color=color, zorder=0, lw=0)


def _draw_body(ax, kin: ClipKinematics, i: int, head: int, camera: Camera, width: int,
               height: int, colors: list[str]) -> None:
    from matplotlib.patches import Circle, Polygon

    pos = kin.body_pos[i]
    px, depth = camera.project(pos, width, height)
    f = (height / 2) / np.tan(np.radians(22.5))
    order = np.argsort(-depth)  # far bones first
    for rank, b in enumerate(order):
        p = kin.parents[b]
        if p >= 0:
            ax.plot(*zip(px[p], px[b]), color=colors[b], lw=max(2.0, 0.05 * f / depth[b]),
                    solid_capstyle="round", zorder=3 + rank / len(order))
    top = pos[head] + [0.0, 0.0, HEAD_LIFT_M]
    (hx, hy), hd = camera.project(top, width, height)
    ax.add_patch(Circle((hx, hy), HEAD_RADIUS_M * f / hd, color="#d9d4cc", ec=TRUNK, lw=1.0,
                        zorder=10))
    for foot in kin.foot_points[i]:
        fp, _ = camera.project(foot, width, height)
        ax.add_patch(Polygon(_hull(fp), closed=True, color=FOOT, zorder=9))


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (monotone chain) of 2-D points (N, 2)."""
    pts = sorted(map(tuple, np.asarray(points, float)))
    if len(pts) < 3:
        return np.array(pts)

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and _turn(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def _turn(o, a, b) -> float:
    """z of the cross product (a - o) x (b - o): > 0 for a left turn."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
