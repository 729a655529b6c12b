"""``python -m pipeline bench end-profile RUN_DIR``: where the end treatment adds jerk and foot
sliding, on an exported run directory (``bench quality``'s or ``run``'s).

For every transition's best run: the report's metrics of the unblended physics and of the
exported clip (``reports.transitions.build_motion``, with the run's manifest's end unless
``--end`` says otherwise), the mean squared jerk per bone group (root, legs = feet and shins,
the rest) and, with ``--frames``, per frame the mean squared jerk over bones ((m/s^3)^2, frame
k = the third difference over frames k..k+3), the root height and each foot's sliding speed
(m/s, blank where the foot is not grounded), so the frames that carry the added part stand
out (``docs/export.md``, "Where the end treatment's jerk and sliding were").

Last line: one JSON object, per transition: the end, the jerk of the unblended and the
exported clip and their ratio, and the exported clip's jerk share of each bone group.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

LEG_WORDS = ("foot", "shin", "calf", "knee", "lower_leg", "lowerleg")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from pipeline.clipend.options import END_TREATMENTS

    parser.add_argument("run_dir", metavar="RUN_DIR", help="an exported run directory")
    parser.add_argument("--end", default=None, choices=END_TREATMENTS,
                        help="the end treatment to profile (default: the run's manifest's)")
    parser.add_argument("--frames", action="store_true", help="print the per-frame table")
    parser.add_argument("--transitions", default=None, metavar="A-B,...",
                        help="only these transitions (default: all with a best run)")


def run(args: argparse.Namespace) -> int:
    from reports.data import load_run_dir
    from reports.transitions import best_runs, build_motion

    root = Path(args.run_dir)
    if not (root / "runs.parquet").is_file():
        print(f"error: {root}: not a run directory (no runs.parquet)")
        return 2
    data = load_run_dir(root)
    only = args.transitions.split(",") if args.transitions else None
    result = {}
    for name, row in best_runs(data.runs, data.exports, data.root).items():
        if row is None or (only and name not in only):
            continue
        m = build_motion(data.root, row, end=args.end)
        print(f"== {name} (end {m.end}, f {row['best_fitness']:.4f}, {len(m.physics)} frames)")
        result[name] = profile(m, frames=args.frames)
    print(json.dumps(result, allow_nan=False))
    return 0


def leg_bones(names: list[str]) -> list[int]:
    """Indices of the bones whose names say foot or shin (the legs' IK moves these most)."""
    return [i for i, n in enumerate(names) if any(w in n.lower() for w in LEG_WORDS)]


def profile(m, *, frames: bool = False) -> dict:
    """Print one transition's profile (a ``reports.transitions.Motion``) and return its
    JSON numbers."""
    from pipeline.quality.kinematics import ClipKinematics
    from pipeline.quality.metrics import squared_jerk

    u, p = m.metrics["unblended"], m.metrics["physics"]
    for k in ("foot_sliding", "ground_penetration", "seam_out", "jerk"):
        print(f"   {k:20s} unblended {getattr(u, k):10.4g}  exported {getattr(p, k):10.4g}")
    ku, kp = ClipKinematics.of(m.rig, m.unblended), m.kin["physics"]
    ju, jp = squared_jerk(ku.body_pos, m.fps), squared_jerk(kp.body_pos, m.fps)
    names = [b.name for b in m.rig.bones]
    legs = leg_bones(names)
    groups = {"root": [0], "legs": legs,
              "rest": [i for i in range(1, len(names)) if i not in legs]}
    shares = {}
    for g, idx in groups.items():
        eu, ep = ju[:, idx].sum() / ju.size, jp[:, idx].sum() / jp.size
        print(f"   jerk {g:5s} ({len(idx):2d} bones): unblended {eu:9.4g}  exported {ep:9.4g}")
        shares[g] = _num(ep / jp.mean()) if jp.size else None
    if frames:
        _frame_table(m, ku, kp, ju, jp, legs)
    print(f"   bones: {names}")
    return {"end": m.end, "jerk_unblended": _num(u.jerk), "jerk_exported": _num(p.jerk),
            "jerk_ratio": _num(p.jerk / u.jerk) if u.jerk else None,
            "jerk_share_exported": shares}


def _frame_table(m, ku, kp, ju: np.ndarray, jp: np.ndarray, legs: list[int]) -> None:
    from pipeline.quality.metrics import sliding_speeds

    def sliding(points):
        speed, grounded = sliding_speeds(points, m.fps)
        return np.where(grounded, speed, np.nan)

    su, sp = sliding(ku.foot_points), sliding(kp.foot_points)
    cells = (lambda a: " ".join("   -  " if np.isnan(v) else f"{v:6.3f}" for v in a))
    n_bones = ju.shape[1]
    print("   frame  jerk_unbl  jerk_exp  (legs exp)  root_z_u root_z_e  slide_u(feet)  "
          "slide_e(feet)")
    for k in range(len(jp)):
        print(f"   {k:4d} {ju[k].mean():10.4g} {jp[k].mean():10.4g} "
              f"{jp[k, legs].sum() / n_bones:10.4g}  {ku.body_pos[k, 0, 2]:7.3f} "
              f"{kp.body_pos[k, 0, 2]:7.3f}  {cells(su[k])}  {cells(sp[k])}")


def _num(v: float) -> float | None:
    return round(float(v), 6) if math.isfinite(v) else None
