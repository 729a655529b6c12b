"""Grid over crossfade-guess parameters and balance gains on one transition (issue 13 probes).

    python benchmarks/grid_guess.py --from walk --from-at 0.8 --to crouch -K 8

For each gain set (``--gains``, ';'-separated step_d,step_v,ankle_d,ankle_v,torso lists, 'off'
for no layer) and each (delay, blend, torque) of the crossfade guess: fitness, cut time, fell
(pipeline.motion.falls, frames up to the cut) and the hips height at the cut. Not a test.
"""

from __future__ import annotations

import argparse
import itertools
import math

import numpy as np

from pipeline.clips import load_clip
from pipeline.motion import ClipState, Sigmas, TransitionSpec, build_problem
from pipeline.motion.balance import BalanceGains
from pipeline.motion.falls import rollout_fall
from pipeline.motion.guesses import CrossfadeGuess, crossfade_controls


def floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--from", dest="source", default="walk")
    ap.add_argument("--from-at", type=float, default=0.8)
    ap.add_argument("--to", dest="target", default="crouch")
    ap.add_argument("--to-at", type=float, default=0.0)
    ap.add_argument("--forward", type=float, default=0.0)
    ap.add_argument("--root-on", action="store_true")
    ap.add_argument("--sigma-J", type=float, default=1000.0)
    ap.add_argument("-K", type=int, default=8)
    ap.add_argument("--delays", default="0.2,0.3,0.4")
    ap.add_argument("--blends", default="0.4,0.5,0.7")
    ap.add_argument("--torques", default="0.8,1.0")
    ap.add_argument("--lead", type=float, default=0.05)
    ap.add_argument("--gains", default="off;0.3,0.3,0.5,0.2,1")
    ap.add_argument("--bone-map", default="", help="example bone map name for both clips")
    a = ap.parse_args()
    bm = ()
    if a.bone_map:
        from pipeline.clips.bonemaps import EXAMPLE_MAPS
        bm = tuple(sorted(EXAMPLE_MAPS[a.bone_map].items()))
    src_bm = bm if "#" in a.source else ()
    tgt_bm = bm if "#" in a.target else ()
    src = load_clip(a.source, rig="humanoid30", bone_map=dict(src_bm) or None)
    tgt = load_clip(a.target, rig="humanoid30", bone_map=dict(tgt_bm) or None)
    combos = list(itertools.product(floats(a.delays), floats(a.blends), floats(a.torques)))
    for gtext in a.gains.split(";"):
        gains = None if gtext == "off" else BalanceGains(*floats(gtext))
        spec = TransitionSpec(source=ClipState(a.source, a.from_at, src_bm),
                              target=ClipState(a.target, a.to_at, tgt_bm),
                              root_offset=(a.forward, 0.0), control_points=a.K,
                              sigmas=Sigmas(R=0.2 if a.root_on else math.inf, J=a.sigma_J),
                              balance=gains)
        p = build_problem(spec)
        X = np.array([p.space.encode(crossfade_controls(
            p.space, src, a.from_at, tgt, a.to_at, CrossfadeGuess(d, b, a.lead, tq)))
            for d, b, tq in combos])
        rollouts = p.simulate(X)
        print(f"gains {gtext}: hard cut {p.hard_cut().fitness:.3g}")
        for (d, b, tq), ro in zip(combos, rollouts):
            r = p.score(ro)
            fall = rollout_fall(p, ro, r.i_max if r.ok else None)
            hips = ro.body_pos[r.i_max, 0, 2] if r.ok else float("nan")
            print(f"  delay {d:.2f} blend {b:.2f} torque {tq:.1f}: f {r.fitness:.3g} cut "
                  f"{r.t_max:.2f} s muP {r.mu_P:.3f} muV {r.mu_V:.3f} muJ {r.mu_J:.3g} "
                  f"hips@cut {hips:.2f} fell {fall.fell} {fall.reason}")


if __name__ == "__main__":
    main()
