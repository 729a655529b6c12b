"""The JSON sidecar written next to each exported transition (``transition.json``).

Keys (all times in seconds, lengths in metres unless named otherwise)::

    schema, package_version, transition, run_id, chain_id, schedule, vary, value, step,
    sampler, seed, repeat,
    source: {state, clip, leave_time}, target: {state, clip, enter_time},
    root_offset: {forward, left}, heading_deg,
    fitness (recorded best of the run), fitness_replayed (this export's re-simulation),
    goal_parts: {f_E, mu_P, mu_R, mu_V, mu_J, mu_D, i_max, t_max}, sigmas: {P, R, V, J, D},
    clip: {fps, frames, duration, rig, clamped_deg, end}, preview: {source_tail_s, transition_s,
    target_head_s}, files: {kind: file name}, frames: {glb, bvh, bvh_units_per_metre}

plus ``status: "ok"``, and the export adds the quality record (``pipeline.quality.record``):
verdict, shipped ("physics" | "crossfade"), falls, metrics, self_penetration_bodies, checks. A
transition that found no transition (``pipeline.motion.run_status``) ships the crossfade: its
sidecar has the same keys with ``status: "no_transition"`` and its ``reason``.

Infinite sigmas (a switched-off goal) are written as the string "inf", NaN as null.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pipeline

SCHEMA = 1
_PARTS = ("f_E", "mu_P", "mu_R", "mu_V", "mu_J", "mu_D")
FRAMES = {"glb": "Y up, +Z forward, +X left, metres (glTF 2.0)",
          "bvh": "Y up, +Z forward, +X left; lengths in bvh_units_per_metre"}


def _num(v: Any) -> Any:
    """JSON-safe number: inf -> 'inf', NaN -> None, numpy scalars -> Python."""
    if v is None:
        return None
    if hasattr(v, "item"):
        v = v.item()
    if isinstance(v, float):
        if math.isnan(v):
            return None
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
    return v


def sidecar(row: dict, spec, clip, files: dict[str, Path], *, clamped: dict[str, float],
            preview: dict[str, float], bvh_scale: float) -> dict[str, Any]:
    """The sidecar dict for one exported transition (``row``: its ``runs.parquet`` row)."""
    parts = _PARTS
    return {
        "schema": SCHEMA,
        "package_version": pipeline.__version__,
        "transition": row["transition"],
        **{k: _num(row.get(k)) for k in ("run_id", "chain_id", "schedule", "vary", "value",
                                         "step", "sampler", "seed", "repeat")},
        "source": {"state": row.get("source"), "clip": spec.source.clip,
                   "leave_time": spec.source.at},
        "target": {"state": row.get("target"), "clip": spec.target.clip,
                   "enter_time": spec.target.at},
        "root_offset": {"forward": spec.root_offset[0], "left": spec.root_offset[1]},
        "heading_deg": spec.heading,
        "fitness": _num(row.get("best_fitness")),
        "fitness_replayed": _num(clip.notes.get("fitness")),
        "goal_parts": {**{p: _num(row.get(f"best_{p}")) for p in parts},
                       "i_max": _num(row.get("best_i_max")), "t_max": _num(row.get("best_t_max"))},
        "sigmas": {n: _num(getattr(spec.sigmas, n)) for n in spec.sigmas.NAMES},
        "clip": {"rig": clip.rig, "fps": clip.fps, "frames": clip.n_frames,
                 "duration": clip.duration, "clamped_deg": clamped,
                 "end": clip.notes.get("end")},
        "preview": preview,
        "files": {k: p.name for k, p in files.items()},
        "frames": {**FRAMES, "bvh_units_per_metre": bvh_scale},
        "status": "ok",
    }
