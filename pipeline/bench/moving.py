"""``python -m pipeline bench moving``: one transition optimized in this process, per seed.

    python -m pipeline bench moving --from walk@0.8 --to crouch -K 5 --samples 4000 \
        --seeds 1,2,3 --sigma R=off

The options are written as a manifest (``OUT/manifest.toml``: one transition, what is not
given left to the manifest's defaults, so a moving transition gets the defaults policy's
"auto" settings exactly as ``run`` would, ``docs/moving.md``), the manifest is loaded, and its
resolved transition is what runs: per seed, the sampler (``seed`` passed to it directly, the
manifest's ``[sampler]`` options) for ``--samples`` evaluations with ``optimize``. Per seed:
the best fitness and its cut time, whether the best clip falls (``pipeline.motion.falls``,
frames up to the cut), its end-pose error before the end treatment, and foot sliding, ground
penetration and the jump into the target of the exported clip against the crossfade's
(``reports.transitions.build_motion``, the report's metrics, with the manifest's end). The best
vectors are kept as ``OUT/best-<seed>.npy``; ``--remeasure`` measures those again (after a
change to the end treatment) instead of optimizing. ``OUT`` defaults to
``runs/bench-moving/<from>-<to>-<key>``, the key a digest of the manifest and the sampler.

Last line: one JSON object: the transition, the sampler, ``up`` (best clips that stay up /
seeds) and per seed its numbers (null where not measurable).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import re
from pathlib import Path

import numpy as np

KEYS = ("f", "f_guess", "hard_cut", "t_cut", "fell", "fall", "mu_J", "mu_V", "end_pose_error", "sliding", "sliding_unblended", "sliding_xfade", "penetration",
        "penetration_xfade", "seam_out", "seam_out_xfade", "duration")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_transition_arguments(parser)
    parser.add_argument("--samples", type=int, default=3000,
                        help="evaluations per seed (default 3000)")
    parser.add_argument("--random", type=int, default=0, metavar="N",
                        help="uniform random samples before the sampler's own (default 0)")
    parser.add_argument("--sampler", default=None,
                        help="the sampler (default: the manifest's, pipeline.defaults.SAMPLER)")
    parser.add_argument("--sigma0", type=float, default=None,
                        help="[sampler] cma_sigma0 (default: the sampler config's)")
    parser.add_argument("--seeds", default="1,2,3", help="comma-separated seeds (default 1,2,3)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="where the manifest and best vectors go (default "
                             "runs/bench-moving/<from>-<to>-<key>)")
    parser.add_argument("--remeasure", action="store_true",
                        help="measure OUT/best-<seed>.npy again instead of optimizing")


def run(args: argparse.Namespace) -> int:
    from pipeline.errors import PipelineError

    try:
        seeds = _seeds(args.seeds)
        manifest, text = load(manifest_dict(args, samples=args.samples,
                                            random_samples=args.random,
                                            sampler=args.sampler, sigma0=args.sigma0))
    except (ValueError, PipelineError) as exc:
        print(f"error: {exc}")
        return 2
    tr = manifest.transitions[0]
    sampler = manifest.samplers[0]
    out = Path(args.out or _default_out(tr.name, text, sampler))
    out.mkdir(parents=True, exist_ok=True)
    (out / "manifest.toml").write_text(text)
    print(f"bench moving: {tr.name} ({'moving' if tr.settings.moving else 'still'}), "
          f"{sampler}, {tr.settings.samples} samples, seeds {args.seeds} -> {out}", flush=True)
    rows = {}
    for seed in seeds:
        path = out / f"best-{seed}.npy"
        if args.remeasure and not path.is_file():
            print(f"error: --remeasure: {path} does not exist (run without --remeasure first)")
            return 2
        row = measure_seed(manifest, path, seed, sampler, optimize=not args.remeasure)
        rows[seed] = row
        print(json.dumps({"seed": seed, **_rounded(row)}), flush=True)
    _print_summary(rows)
    up = sum(not r["fell"] for r in rows.values())
    print(json.dumps({"transition": tr.name, "sampler": sampler, "samples": tr.settings.samples,
                      "up": f"{up}/{len(rows)}",
                      "seeds": {str(s): _rounded(r) for s, r in rows.items()}},
                     allow_nan=False))
    return 0


def _seeds(text: str) -> list[int]:
    try:
        return [int(s) for s in text.split(",")]
    except ValueError:
        raise ValueError(f"--seeds: expected comma-separated integers, got {text!r}") from None


def _default_out(name: str, text: str, sampler: str) -> Path:
    key = hashlib.sha256((text + sampler).encode()).hexdigest()[:12]
    return Path("runs") / "bench-moving" / f"{name}-{key}"


def measure_seed(manifest, path: Path, seed: int, sampler: str, *, optimize: bool) -> dict:
    """One seed's numbers (``KEYS``): optimized and saved to ``path`` first if ``optimize``,
    else the vector saved there measured again."""
    from pipeline.manifest.specs import base_spec
    from pipeline.motion import build_problem
    from pipeline.motion.falls import rollout_fall

    tr = manifest.transitions[0]
    spec = base_spec(manifest, tr)
    p = build_problem(spec)
    if optimize:
        np.save(path, _optimize(p, manifest, sampler, seed))
    x = np.load(path, allow_pickle=False)
    ro = p.simulate(np.asarray(x, float)[None])[0]
    r = p.score(ro)
    fall = rollout_fall(p, ro, r.i_max)
    out = {"f": r.fitness, "f_guess": p.evaluate(p.initial_guess()).fitness,
           "hard_cut": p.hard_cut().fitness, "t_cut": r.t_max, "fell": fall.fell,
           "fall": fall.reason, "mu_J": r.mu_J, "mu_V": r.mu_V}
    out.update(clip_quality(spec, path, end=manifest.export_end))
    return out


def _optimize(problem, manifest, sampler: str, seed: int) -> np.ndarray:
    """The best vector of ``seed``'s run of ``sampler``, configured as the manifest says."""
    from pipeline.samplers import SamplerConfig, make_sampler, optimize

    s = manifest.transitions[0].settings
    config = SamplerConfig.from_dict({**dict(manifest.sampler_options),
                                      "n_random": s.random_samples,
                                      "batch_size": s.batch_size})
    smp = make_sampler(sampler, problem.dim, seed=seed, config=config)
    smp.begin_run(problem.initial_guess())
    res = optimize(problem, smp, s.samples, batch_size=s.batch_size)
    return np.asarray(res.best_x)


def _rounded(row: dict) -> dict:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else
                round(v, 5) if isinstance(v, float) else v) for k, v in row.items()}


def _print_summary(rows: dict[int, dict]) -> None:
    up = sum(not r["fell"] for r in rows.values())
    rs = list(rows.values())
    print(f"# summary: {up}/{len(rs)} best clips stay up; f "
          + ", ".join(f"{r['f']:.3g}" for r in rs) + "; end-pose error "
          + ", ".join(f"{r['end_pose_error']:.3f}" for r in rs) + " m; sliding "
          + ", ".join(f"{r['sliding']:.3f}/{r['sliding_xfade']:.3f}" for r in rs)
          + " m/s (clip/crossfade)", flush=True)


def add_transition_arguments(parser: argparse.ArgumentParser) -> None:
    """The options that say which transition and which of its settings (unset: the
    manifest's defaults, "auto" included)."""
    parser.add_argument("--from", dest="source", default="walk@0.8", metavar="CLIP[@T]",
                        help="the source state: a built-in clip or a clip file, at T s "
                             "(default walk@0.8)")
    parser.add_argument("--to", dest="target", default="crouch@0", metavar="CLIP[@T]",
                        help="the target state (default crouch@0)")
    parser.add_argument("--bone-map", default=None, metavar="NAME",
                        help="bone map of the states given as files (e.g. robot-expressive)")
    parser.add_argument("--forward", type=float, default=None, metavar="M",
                        help="root goal offset forward (m; default 0)")
    parser.add_argument("-K", dest="control_points", type=int, default=None,
                        help="control points (default: the manifest's)")
    parser.add_argument("--sigma", action="append", default=[], metavar="NAME=VALUE",
                        help="a goal sigma: a number, off or auto (repeatable; e.g. R=off)")
    parser.add_argument("--balance", default=None, choices=("auto", "on", "off"),
                        help="the balance layer (default auto)")
    parser.add_argument("--guess", default=None, metavar="auto|thesis|crossfade|D,B,L,T",
                        help="the initial guess; four numbers: the crossfade guess's delay, "
                             "blend, lead, torque (default auto)")
    parser.add_argument("--min-duration", type=float, default=None, metavar="S",
                        help="shortest transition (s; default the manifest's)")


def _state(ref: str, bone_map: str | None) -> dict:
    """A manifest state from CLIP[@T] (a file path made absolute: the manifest is elsewhere)."""
    from pipeline.manifest.external import is_file_ref

    clip, _, at = ref.rpartition("@") if "@" in ref else (ref, "", "0")
    try:
        state = {"clip": clip, "at": float(at)}
    except ValueError:
        raise ValueError(f"--from/--to: expected CLIP[@T] (T in s), got {ref!r}") from None
    if is_file_ref(clip):
        path, _, anim = clip.partition("#")
        state["clip"] = str(Path(path).resolve()) + (f"#{anim}" if anim else "")
        if bone_map:
            state["bone_map"] = bone_map
    return state


def _state_names(source: str, target: str) -> tuple[str, str]:
    """State names from the clips (``walk``, ``RobotExpressive_Walking``), distinct."""
    def name(ref: str) -> str:
        clip = ref.rpartition("@")[0] if "@" in ref else ref
        path, _, anim = clip.partition("#")
        text = Path(path).stem + (f"_{anim}" if anim else "")
        text = re.sub(r"[^A-Za-z0-9_]", "_", text)
        return text if text[:1].isalpha() else f"s_{text}"

    a, b = name(source), name(target)
    return (a, b) if a != b else (f"{a}_from", f"{b}_to")


def _sigma_value(text: str) -> float | str:
    name, sep, value = text.partition("=")
    try:
        if not sep:
            raise ValueError
        return value if value in ("auto", "off", "inf") else float(value)
    except ValueError:
        raise ValueError(f"--sigma: expected NAME=VALUE (a number, off or auto), got {text!r}"
                         ) from None


def manifest_dict(args: argparse.Namespace, *, samples: int, random_samples: int,
                  sampler: str | None, sigma0: float | None) -> dict:
    """The one-transition manifest the options describe (unset options left out)."""
    names = _state_names(args.source, args.target)
    tr: dict = {"from": names[0], "to": names[1]}
    if args.forward is not None:
        tr["root_offset"] = [args.forward, 0.0]
    if args.sigma:
        tr["sigma"] = {t.partition("=")[0]: _sigma_value(t) for t in args.sigma}
    if args.balance is not None:
        tr["balance"] = {"auto": "auto", "on": True, "off": False}[args.balance]
    if args.guess is not None:
        g = args.guess
        tr["guess"] = g if g in ("auto", "thesis", "crossfade") else dict(zip(
            ("delay", "blend", "lead", "torque"), (float(v) for v in g.split(","))))
    if args.min_duration is not None:
        tr["min_duration"] = args.min_duration
    defaults: dict = {"samples": samples, "random_samples": random_samples, "batch_size": 32}
    if args.control_points is not None:
        defaults["control_points"] = args.control_points
    if sampler:
        defaults["samplers"] = [sampler]
    data = {"name": "bench-moving", "defaults": defaults,
            "states": {names[0]: _state(args.source, args.bone_map),
                       names[1]: _state(args.target, args.bone_map)},
            "transitions": [tr]}
    if sigma0 is not None:
        data["sampler"] = {"cma_sigma0": sigma0}
    return data


def load(data: dict):
    """(the loaded ``Manifest``, its TOML text): written to a temporary file and read by
    ``load_manifest``, so every check and default of a manifest applies."""
    import tempfile

    from pipeline.manifest import dumps_toml, load_manifest

    from pipeline.errors import ManifestError

    text = dumps_toml(data, "python -m pipeline bench moving: the transition it ran")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench-moving.toml"
        path.write_text(text)
        try:
            return load_manifest(path), text
        except ManifestError as exc:  # name the options, not the temporary file
            raise ManifestError(exc.message, field=exc.field,
                                source="bench moving's options (as a manifest)") from None


def clip_quality(spec, path: Path, *, end: str) -> dict:
    """The report's metrics of the clip of the vector saved at ``path`` and its crossfade."""
    from pipeline.jobs import spec_to_json
    from reports.transitions import build_motion

    m = build_motion(path.parent, {"spec_json": spec_to_json(spec), "best_path": path.name},
                     end=end)
    phys, cross, raw = m.metrics["physics"], m.metrics["crossfade"], m.metrics["unblended"]
    # end-pose error before any end treatment: the unblended motion's last frame (the exported
    # clip ends on the goal pose by construction)
    return {"end_pose_error": raw.end_pose_error, "sliding": phys.foot_sliding,
            "sliding_unblended": raw.foot_sliding, "sliding_xfade": cross.foot_sliding,
            "penetration": phys.ground_penetration,
            "penetration_xfade": cross.ground_penetration, "seam_out": phys.seam_out,
            "seam_out_xfade": cross.seam_out, "duration": m.duration}
