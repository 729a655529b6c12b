"""A real optimization on a transition out of a moving clip, in this process (issue 13).

    nice python benchmarks/opt_moving.py --from walk --from-at 0.8 --to crouch \
        --balance on --guess 0.3,0.5,0.05,1.0 -K 8 --sampler cma --samples 3000 --seeds 1,2,3

Per seed: the best fitness and its cut time, whether the best clip falls (pipeline.motion.falls,
frames up to the cut), its end-pose error before the end blend, and foot sliding / ground
penetration of the shipped clip against the crossfade's (reports.transitions.build_motion, the
report's own metrics). One line per seed plus a summary; ``--save DIR`` keeps best vectors.
Not a test: the numbers quoted in the issue come from here.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.jobs import spec_to_json
from pipeline.motion import ClipState, Sigmas, TransitionSpec, build_problem
from pipeline.motion.balance import BalanceGains
from pipeline.motion.falls import rollout_fall
from pipeline.motion.guesses import CrossfadeGuess
from pipeline.samplers import SamplerConfig, make_sampler, optimize


def build_spec(a) -> TransitionSpec:
    bm = ()
    if a.bone_map:
        from pipeline.clips.bonemaps import EXAMPLE_MAPS
        bm = tuple(sorted(EXAMPLE_MAPS[a.bone_map].items()))
    balance = None
    if a.balance == "on":
        balance = BalanceGains()
    elif a.balance:
        balance = BalanceGains(*map(float, a.balance.split(",")))
    guess = CrossfadeGuess(*map(float, a.guess.split(","))) if a.guess else None
    return TransitionSpec(
        source=ClipState(a.source, a.from_at, bm if "#" in a.source else ()),
        target=ClipState(a.target, a.to_at, bm if "#" in a.target else ()),
        root_offset=(a.forward, 0.0), control_points=a.K,
        sigmas=Sigmas(P=a.sigma_P, R=a.sigma_R, V=a.sigma_V, J=a.sigma_J, S=a.sigma_S),
        balance=balance,
        guess=guess, min_duration=a.min_duration)


def spec_key(spec, a) -> str:
    import hashlib

    text = spec_to_json(spec) + f"{a.sampler}{a.sigma0}{a.samples}{a.random}"
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def quality(spec, x) -> dict:
    """The report's metrics of the best clip and its crossfade."""
    from reports.transitions import build_motion

    with tempfile.TemporaryDirectory() as tmp:
        np.save(Path(tmp) / "x.npy", x)
        m = build_motion(Path(tmp), {"spec_json": spec_to_json(spec), "best_path": "x.npy"})
    phys, cross, raw = m.metrics["physics"], m.metrics["crossfade"], m.metrics["unblended"]
    # end-pose error before any end treatment: the unblended motion's last frame (the exported
    # clip ends on the goal pose by construction)
    return {"end_pose_error": raw.end_pose_error, "sliding": phys.foot_sliding,
            "sliding_unblended": raw.foot_sliding, "sliding_xfade": cross.foot_sliding,
            "penetration": phys.ground_penetration,
            "penetration_xfade": cross.ground_penetration, "seam_out": phys.seam_out,
            "seam_out_xfade": cross.seam_out, "duration": m.duration, "fall_report": m.fall}


def one_run(spec, a, seed: int) -> dict:
    p = build_problem(spec)
    options = {"n_random": a.random, "batch_size": 32}
    if a.sampler == "cma":
        options["cma_sigma0"] = a.sigma0
    sampler = make_sampler(a.sampler, p.dim, seed=seed, config=SamplerConfig.from_dict(options))
    x0 = p.initial_guess()
    sampler.begin_run(x0)
    t0 = time.perf_counter()
    res = optimize(p, sampler, a.samples, batch_size=32)
    wall = time.perf_counter() - t0
    x = np.asarray(res.best_x)
    ro = p.simulate(x[None])[0]
    r = p.score(ro)
    fall = rollout_fall(p, ro, r.i_max)
    out = {"seed": seed, "f": r.fitness, "f_guess": p.evaluate(x0).fitness,
           "hard_cut": p.hard_cut().fitness, "t_cut": r.t_max, "fell": fall.fell,
           "fall": fall.reason, "mu_J": r.mu_J, "mu_V": r.mu_V, "wall_s": wall,
           "zero_rate": float(np.mean(res.fitness == 0))}
    out.update(quality(spec, x))
    save = Path(a.save or Path(tempfile.gettempdir()) / "opt_moving" / spec_key(spec, a))
    save.mkdir(parents=True, exist_ok=True)
    np.save(save / f"best-{seed}.npy", x)
    out["saved"] = str(save / f"best-{seed}.npy")
    return out


def make_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser()
    ap.add_argument("--from", dest="source", default="walk")
    ap.add_argument("--from-at", type=float, default=0.8)
    ap.add_argument("--to", dest="target", default="crouch")
    ap.add_argument("--to-at", type=float, default=0.0)
    ap.add_argument("--forward", type=float, default=0.0)
    ap.add_argument("--sigma-R", type=float, default=math.inf)
    ap.add_argument("--sigma-J", type=float, default=1000.0)
    ap.add_argument("--sigma-P", type=float, default=0.05)  # the moving default
    ap.add_argument("--sigma-V", type=float, default=0.4)
    ap.add_argument("--sigma-S", type=float, default=0.3)  # the moving default; inf: off
    ap.add_argument("--min-duration", type=float, default=0.3)
    ap.add_argument("-K", type=int, default=8)
    ap.add_argument("--balance", default="on")
    ap.add_argument("--guess", default="0.3,0.5,0.05,1.0")
    ap.add_argument("--bone-map", default="")
    ap.add_argument("--sampler", default="cma")
    ap.add_argument("--sigma0", type=float, default=0.03)
    ap.add_argument("--random", type=int, default=0)
    ap.add_argument("--samples", type=int, default=3000)
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--save", default="")
    return ap


def main() -> None:
    a = make_parser().parse_args()
    spec = build_spec(a)
    print(f"# {a.source}@{a.from_at} -> {a.target}@{a.to_at} K {a.K} balance {a.balance or 'off'}"
          f" guess {a.guess or 'thesis'} sampler {a.sampler} sigma0 {a.sigma0} samples "
          f"{a.samples} sJ {a.sigma_J} sR {a.sigma_R} sP {a.sigma_P} sV {a.sigma_V} "
          f"sS {a.sigma_S} min_duration {a.min_duration} forward {a.forward}", flush=True)
    rows = []
    for seed in map(int, a.seeds.split(",")):
        row = one_run(spec, a, seed)
        rows.append(row)
        print(json.dumps({k: (round(v, 5) if isinstance(v, float) else v)
                          for k, v in row.items()}), flush=True)
    ok = [r for r in rows if not r["fell"]]
    print(f"# summary: {len(ok)}/{len(rows)} best clips stay up; f "
          + ", ".join(f"{r['f']:.3g}" for r in rows) + "; end-pose error "
          + ", ".join(f"{r['end_pose_error']:.3f}" for r in rows) + " m; sliding "
          + ", ".join(f"{r['sliding']:.3f}/{r['sliding_xfade']:.3f}" for r in rows)
          + " m/s (clip/crossfade)", flush=True)


if __name__ == "__main__":
    main()
