"""Through a standing pose: a transition out of or into a seat ships as two physics clips.

A seated character stands up before it walks off, and stops standing before it sits down.
The simulated robot does the same when asked in two steps: on the studio graph RobotExpressive's
Sitting -> stand and -> crouch ship physics better, while Sitting -> walk, -> CMU walk, ->
Walking, -> Running and -> Idle, asked in one step, never rose off the seat at 4000 samples
over two seeds (the body 0.3 m below the target's hips at every cut, the end did the stand-up:
mean squared jerk 4-75x the simulation's; -> walk falls). So where a transition leaves or
enters a *supported* state (one with ``[[states.NAME.boxes]]``: its seat) and its own clip
does not ship physics better, the export tries it *via* a still state ``S`` (a state that does
not move, ``pipeline.defaults.MOVING_SPEED``, and has no props of its own): the exported
``A -> S`` clip, then ``S -> B``'s placed rigidly so its first frame is ``A -> S``'s last. Both
clips end exactly on their target's pose with its velocity, and ``S -> B`` starts from that
pose and velocity, so the seam is the pose ``S`` itself.

The composite is measured as every clip is (``pipeline.quality.motion``): against the
crossfade from ``A`` to ``B`` of the same length; its *unblended* motion is the two
simulations, each measured on its own and pooled (jerk and sliding averaged over both
simulations' samples; no jump at the seam between them), so what the two end treatments add
is what the check sees. Either simulation falling is a fall. It ships only when its verdict is
physics better and its two clips are each shipped physics better; of several such states the
shortest composite ships. The sidecar says so: ``"via": {"state", "legs": [{"transition",
"run_id", "cut", "frames"}], "direct": the one-step clip's verdict}``. Times in s, positions
in m.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

VIA = "via"
VIA_POSE = "via_pose"  # a composite clip's notes: {"clip", "at", "bone_map", "frame"} of S


@dataclass(frozen=True)
class Leg:
    """One of the two exported clips a composite plays: its transition, the row of the run it
    shipped, and its cut as the sidecar records it (``CutChoice.describe``)."""

    transition: str
    row: dict
    cut: dict


@dataclass(frozen=True)
class ViaClip:
    """A composite: the still state it passes, its two legs, the clip (``Clip``), what the
    clamp changed (degrees) and its measured ``Motion``."""

    state: str
    legs: tuple[Leg, Leg]
    clip: object
    clamped: dict
    motion: object

    def describe(self, direct_verdict: str) -> dict:
        """The sidecar's ``via`` entry (``direct_verdict``: the one-step clip's verdict)."""
        seam = int(self.clip.notes[VIA_POSE]["frame"])
        frames = (seam + 1, self.clip.n_frames - seam)
        return {"state": self.state, "direct": direct_verdict,
                "legs": [{"transition": g.transition, "run_id": str(g.row["run_id"]),
                          "cut": g.cut, "frames": n} for g, n in zip(self.legs, frames)]}


def compose(first: np.ndarray, second: np.ndarray) -> tuple[np.ndarray, object]:
    """(F1 + F2 - 1, 7 + J) frames ``first`` (F1, 7 + J) then ``second`` (F2, 7 + J) placed on
    the ground plane so that its first frame's root stands where ``first``'s last does, facing
    its way (that shared frame once); and the placement (``Placement``) applied to ``second``."""
    from pipeline.quality.crossfade import Placement

    first, second = np.asarray(first, float), np.asarray(second, float)
    place = Placement.between(second[0], first[-1])
    return np.concatenate([first, place.apply(second)[1:]]), place


def via_enabled(run_dir: Path) -> bool:
    """Whether the run directory's resolved manifest lets transitions ship through a still
    state (``[export] via``, default true; true when it cannot be read)."""
    from pipeline.export.run import export_setting

    return export_setting(run_dir, "via", True, (True, False)) is not False


def state_roles(run_dir: Path) -> tuple[set[str], set[str]]:
    """(supported, still) state names of a run directory's resolved manifest: states with
    props of their own, and states without props that do not move (their clip loaded)."""
    from pipeline.defaults import MOVING_SPEED
    from pipeline.errors import PipelineError
    from pipeline.motion.moving import state_speed

    data = tomllib.loads((Path(run_dir) / "manifest.resolved.toml").read_text())
    rig = str(data.get("rig", "humanoid30"))
    states = data.get("states") or {}
    supported = {name for name, st in states.items() if st.get("boxes")}
    still: set[str] = set()
    if not supported:  # nothing to go through a still state for
        return supported, still
    for name, st in states.items():
        if name in supported:
            continue
        bone_map = tuple(sorted(dict(st.get("bone_map") or {}).items()))
        try:
            speed = state_speed(rig, str(st["clip"]), float(st.get("at", 0.0)), bone_map)
        except PipelineError:  # a clip that moved since the run: not a state to pass
            continue
        if speed <= MOVING_SPEED:
            still.add(name)
    return supported, still


def candidates(source: str, target: str, physics_better: set[tuple[str, str]],
               supported: set[str], still: set[str]) -> list[str]:
    """The still states S to try between ``source`` and ``target`` (sorted): only for a
    transition leaving or entering a supported state, and only where ``(source, S)`` and
    ``(S, target)`` are both in ``physics_better`` (pairs whose clip ships physics better)."""
    if source not in supported and target not in supported:
        return []
    return [s for s in sorted(still) if s not in (source, target)
            and (source, s) in physics_better and (s, target) in physics_better]


def pooled_unblended(rig, fps: float, parts) -> object:
    """The composite's unblended ``ClipMetrics`` from its legs' ``Motion``s: jerk and foot
    sliding averaged over both simulations' samples (each differenced on its own frames),
    penetrations their worst, the seam into the composite the first's, the end-pose error
    the second's."""
    from pipeline.quality.kinematics import ClipKinematics
    from pipeline.quality.metrics import ClipMetrics, sliding_speeds, squared_jerk

    jerk, slide = [], []
    for m in parts:
        kin = ClipKinematics.of(rig, m.unblended)
        if len(m.unblended) >= 4:
            jerk.append(squared_jerk(kin.body_pos, fps).ravel())
        if len(m.unblended) >= 2:
            speed, grounded = sliding_speeds(kin.foot_points, fps)
            slide.append(speed[grounded])
    jerk, slide = np.concatenate(jerk or [[]]), np.concatenate(slide or [[]])
    first, last = parts[0].metrics["unblended"], parts[-1].metrics["unblended"]

    def worst(key: str) -> float:
        vals = [getattr(m.metrics["unblended"], key) for m in parts]
        vals = [v for v in vals if math.isfinite(v)]
        return max(vals) if vals else math.nan

    return ClipMetrics(
        foot_sliding=float(slide.mean()) if slide.size else math.nan,
        ground_penetration=worst("ground_penetration"), end_pose_error=last.end_pose_error,
        seam_in=first.seam_in, seam_out=math.nan,
        jerk=float(jerk.mean()) if jerk.size else math.nan,
        self_penetration=worst("self_penetration"))


def via_motion(problem, frames: np.ndarray, parts, place, *, end: str) -> object:
    """The composite's ``Motion`` for ``problem``'s transition (its source and target, its
    crossfade): ``frames`` (F, 7 + J) the composite, ``parts`` its legs' ``Motion``s,
    ``place`` the second leg's placement (``compose``)."""
    from pipeline.quality.crossfade import Placement, crossfade_frames, heading
    from pipeline.quality.motion import Motion, context_frames, measure_all, state_clips

    spec, fps = problem.spec, parts[0].fps
    src, tgt = state_clips(spec)
    goal_q = np.asarray(frames[-1])
    placement = Placement.between(tgt.sample(spec.target.at), goal_q)
    cross = crossfade_frames(src, spec.source.at, tgt, spec.target.at, placement,
                             len(frames), fps)
    before, after = context_frames(src, spec.source.at, tgt, spec.target.at, placement, fps)
    unblended = np.concatenate([parts[0].unblended, place.apply(parts[1].unblended)])
    m = Motion(problem.rig, spec, fps, np.asarray(frames), cross, unblended, before, after,
               heading(problem.start.qpos), (len(frames) - 1) / fps, end=end)
    m.fall = "; ".join(f"leg {k + 1}: {p.fall}" for k, p in enumerate(parts) if p.fall)
    measure_all(m, goal_q, src.sample(spec.source.at),
                placement.apply(tgt.sample(spec.target.at)))
    m.metrics["unblended"] = pooled_unblended(problem.rig, fps, parts)
    return m


def build_via(run_dir: Path, name: str, problem, state: str, legs: tuple[Leg, Leg], *,
              fps: float, end: str, cut: str, specs: dict | None = None,
              cache: dict | None = None) -> ViaClip:
    """The composite of ``legs`` for ``problem``'s transition ``name`` through ``state``: each
    leg's exported clip rebuilt as exported (``choice.rebuild_run``; ``cache``: leg
    transition -> its rebuilt ``CutChoice``, filled and reused), joined and measured."""
    from pipeline.clipend.join import smooth_seam
    from pipeline.clips import Clip
    from pipeline.export.choice import rebuild_run
    from pipeline.export.preview import clamp_to_limits

    cache = {} if cache is None else cache
    for g in legs:
        if g.transition not in cache:
            cache[g.transition] = rebuild_run(run_dir, g.transition, g.row, specs or {},
                                              fps=fps, end=end, cut=cut, again=g.cut)[-1]
    built = [cache[g.transition] for g in legs]
    frames, place = compose(built[0].clip.qpos, built[1].clip.qpos)
    seam = built[0].clip.n_frames - 1
    frames = smooth_seam(problem.rig.base_model(), frames, seam, fps=fps)
    still = _spec(legs[0].row, specs).target  # S as the first leg's goal
    clip, clamped = clamp_to_limits(Clip(name, problem.rig.name, fps, frames, "simulation",
                                         {"end": built[0].clip.notes.get("end", end),
                                          "fitness": None, VIA: state,
                                          VIA_POSE: {"clip": still.clip, "at": still.at,
                                                     "bone_map": [list(p) for p in
                                                                  still.bone_map],
                                                     "frame": seam}}))
    for b in built:
        for joint, deg in b.clamped.items():
            clamped[joint] = max(clamped.get(joint, 0.0), deg)
    motion = via_motion(problem, clip.qpos, [b.motion for b in built], place, end=end)
    return ViaClip(state, legs, clip, clamped, motion)


WriteFn = Callable[[str, dict, object, object, dict, dict], object]


def choose_via(run_dir: Path, metas: dict[str, dict], rows: dict[str, list[dict]],
               specs: dict, *, fps: float, end: str, cut: str) -> dict[str, tuple]:
    """transition -> (``ViaClip``, its own shipped row, its problem) for every transition that
    ships through a still state (module docstring).

    metas: transition -> its sidecar as the export wrote it (at least ``source.state``,
    ``target.state``, ``verdict``, ``shipped``, ``run_id``, ``cut``); rows: transition -> its
    ok run rows; specs: run id -> spec (the row's ``spec_json`` otherwise)."""
    from pipeline.motion import build_problem
    from pipeline.quality.verdict import PHYSICS_BETTER

    supported, still = state_roles(run_dir)
    if not supported:
        return {}
    pair = {name: (m["source"]["state"], m["target"]["state"]) for name, m in metas.items()}
    by_pair: dict[tuple[str, str], str] = {}
    for n in sorted(metas):
        if metas[n].get("verdict") == PHYSICS_BETTER and metas[n].get("shipped") == "physics":
            by_pair.setdefault(pair[n], n)
    chosen, cache = {}, {}  # the legs' clips, rebuilt once for every composite they are in
    for name in sorted(metas):
        meta = metas[name]
        if meta.get("verdict") == PHYSICS_BETTER or meta.get("status", "ok") != "ok":
            continue
        row = _row(rows.get(name, []), meta.get("run_id"))
        states = candidates(*pair[name], set(by_pair), supported, still)
        if row is None or not states:
            continue
        problem = build_problem(_spec(row, specs))
        best = None
        for s in states:
            legs = tuple(_leg(by_pair[p], metas, rows) for p in ((pair[name][0], s),
                                                                  (s, pair[name][1])))
            if None in legs:
                continue
            via = build_via(run_dir, name, problem, s, legs, fps=fps, end=end, cut=cut,
                            specs=specs, cache=cache)
            if via.motion.verdict == PHYSICS_BETTER and (
                    best is None or via.clip.n_frames < best.clip.n_frames):
                best = via
        if best is not None:
            chosen[name] = (best, row, problem)
    return chosen


def ship_via(run_dir: Path, metas: dict[str, dict], rows: dict[str, list[dict]], specs: dict,
             *, fps: float, end: str, cut: str, write: WriteFn) -> dict[str, object]:
    """Ship the composite where it wins (``choose_via``); returns transition -> what
    ``write`` returned, for the transitions shipped through a still state.
    write(name, row, problem, clip, clamped, extra) writes a transition's files (the
    export's own writer)."""
    from pipeline.quality.record import quality_record

    shipped = {}
    for name, (via, row, problem) in choose_via(run_dir, metas, rows, specs, fps=fps,
                                                end=end, cut=cut).items():
        meta = metas[name]
        shipped[name] = write(name, row, problem, via.clip, via.clamped,
                              {"fitness_replayed": meta.get("fitness_replayed"),
                               "cut": meta.get("cut"), **quality_record(via.motion),
                               VIA: via.describe(meta.get("verdict", ""))})
    return shipped


def _spec(row: dict, specs: dict | None):
    """The transition spec of a run row (``specs``: run id -> spec, else its ``spec_json``)."""
    from pipeline.jobs import spec_from_json

    return (specs or {}).get(row["run_id"]) or spec_from_json(row["spec_json"])


def _row(rows: list[dict], run_id) -> dict | None:
    """The row of ``rows`` with ``run_id`` (None if none)."""
    return next((r for r in rows if r.get("run_id") == run_id), None)


def _leg(name: str, metas: dict[str, dict], rows: dict[str, list[dict]]) -> Leg | None:
    """The exported clip of transition ``name`` as a leg (None without its run's row)."""
    meta = metas[name]
    row = _row(rows.get(name, []), meta.get("run_id"))
    return None if row is None or not meta.get("cut") else Leg(name, row, meta["cut"])


def rebuild_via(run_dir: Path, row: dict, via: dict, *, fps: float, end: str, cut: str
                ) -> object:
    """The ``Motion`` of an exported composite (its sidecar's ``via`` entry) for the report:
    its legs' runs read from the store by run id, rebuilt as the export built them."""
    from pipeline.motion import build_problem
    from pipeline.store import load_runs

    runs = load_runs(run_dir)
    by_id = {r["run_id"]: r for r in (x.to_dict() for _, x in runs.iterrows())}
    legs = tuple(Leg(g["transition"], by_id[g["run_id"]], g["cut"]) for g in via["legs"])
    problem = build_problem(_spec(row, None))
    return build_via(run_dir, str(row.get("transition", "")), problem, via["state"], legs,
                     fps=fps, end=end, cut=cut).motion


def read_metas(exported) -> dict[str, dict]:
    """transition -> its sidecar, for every exported transition that wrote one."""
    out = {}
    for e in exported:
        path = e.files.get("transition.json")
        if path is not None and Path(path).is_file():
            out[e.transition] = json.loads(Path(path).read_text())
    return out
