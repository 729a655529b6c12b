"""Where does the end treatment add jerk and foot sliding? (issue 12)

    python benchmarks/end_profile.py RUN_DIR [--end planted|inertialize|linear]
        [--frames] [--transitions a-b,...]

For every transition's best run of an exported run directory (``bench quality`` or ``run``):
the report's metrics of the unblended physics and of the exported clip, and per frame the mean
squared jerk over bones ((m/s^3)^2, frame k = the third difference over frames k..k+3) and the
foot sliding (m/s, per foot, blank where the foot is not grounded), so the frames that carry
the added part stand out. Also split by bone group (feet+shins, root, the rest).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def per_frame_jerk(body_pos: np.ndarray, fps: float) -> np.ndarray:
    """(F - 3, B) squared jerk per frame and bone."""
    return np.sum((np.diff(body_pos, n=3, axis=0) * fps ** 3) ** 2, axis=-1)


def per_frame_sliding(foot_points: np.ndarray, fps: float, h: float = 0.02) -> np.ndarray:
    """(F - 1, feet) sliding speed, NaN where the foot is not grounded."""
    low = foot_points[..., 2] <= h
    both = low[:-1] & low[1:]
    speed = np.linalg.norm(np.diff(foot_points[..., :2], axis=0), axis=-1) * fps
    speed = np.where(both, speed, np.inf).min(axis=-1)
    return np.where(np.isfinite(speed), speed, np.nan)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run_dir")
    ap.add_argument("--end", default=None)
    ap.add_argument("--frames", action="store_true", help="print the per-frame table")
    ap.add_argument("--transitions", default=None)
    args = ap.parse_args()
    from reports.data import load_run_dir
    from reports.kinematics import ClipKinematics
    from reports.transitions import best_runs, build_motion

    data = load_run_dir(Path(args.run_dir))
    only = args.transitions.split(",") if args.transitions else None
    for name, row in best_runs(data.runs, data.exports, data.root).items():
        if row is None or (only and name not in only):
            continue
        m = build_motion(data.root, row, end=args.end)
        u, p = m.metrics["unblended"], m.metrics["physics"]
        print(f"== {name} (end {m.end}, f {row['best_fitness']:.4f}, {len(m.physics)} frames)")
        for k in ("foot_sliding", "ground_penetration", "seam_out", "jerk"):
            print(f"   {k:20s} unblended {getattr(u, k):10.4g}  exported {getattr(p, k):10.4g}")
        ku = ClipKinematics.of(m.rig, m.unblended)
        kp = m.kin["physics"]
        ju, jp = per_frame_jerk(ku.body_pos, m.fps), per_frame_jerk(kp.body_pos, m.fps)
        names = [b.name for b in m.rig.bones]
        legs = [i for i, n in enumerate(names) if any(s in n.lower() for s in
                                                      ("foot", "shin", "calf", "knee", "lower_leg", "lowerleg"))]
        groups = {"root": [0], "legs": legs,
                  "rest": [i for i in range(1, len(names)) if i not in legs]}
        B = len(names)
        for g, idx in groups.items():
            print(f"   jerk share {g:5s} ({len(idx):2d} bones): unblended {ju[:, idx].sum() / ju.size:9.4g}"
                  f"  exported {jp[:, idx].sum() / jp.size:9.4g}")
        su, sp = per_frame_sliding(ku.foot_points, m.fps), per_frame_sliding(kp.foot_points, m.fps)
        if args.frames:
            print("   frame  jerk_unbl  jerk_exp  (legs exp)  root_z_u root_z_e  slide_u(L,R)  slide_e(L,R)")
            for k in range(len(jp)):
                f = lambda a: " ".join("   -  " if np.isnan(v) else f"{v:6.3f}" for v in a)
                print(f"   {k:4d} {ju[k].mean():10.4g} {jp[k].mean():10.4g} {jp[k, legs].sum() / B:10.4g}"
                      f"  {ku.body_pos[k, 0, 2]:7.3f} {kp.body_pos[k, 0, 2]:7.3f}  {f(su[k])}  {f(sp[k])}")
        print(f"   bones: {names}")


if __name__ == "__main__":
    main()
