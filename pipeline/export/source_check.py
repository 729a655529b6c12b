"""How an export on the character's own skeleton meets its states and reads back.

For a run exported with ``[export] skeleton = "source"`` (``docs/export.md``, *On the source
skeleton*):

- ``seam_jumps(run_dir, transition)``: at each seam of the transition's preview on the
  character (the source animation's own frames, the transition, the target animation's own
  frames), the largest angle (rad) any joint of the file turns from one frame to the next, and
  the crossfade's there: a crossfade starts on the source's pose at the leave time and ends on
  the target's at the enter time, so its seams turn each joint as far as the animations
  themselves do in one frame;
- ``round_trip(run_dir, transition, on_rig)``: the transition's file read back with this
  project's importer, against the rig clip it was made from (``on_rig``, the same transition
  exported on the rig and read back): on every mapped joint, without the rig's limits, against
  the rig clip plus what the export carries in the rig's angles (``carried``); with them, on
  the bones that carry nothing.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.clips import load_clip
from pipeline.clips.character import split_ref
from pipeline.export.file_skeleton import file_skeleton


@dataclass(frozen=True)
class SeamJumps:
    """Largest per-joint angle jumps (rad) into (``seam_in``) and out of (``seam_out``) the
    transition, and the crossfade's (``crossfade_in``, ``crossfade_out``); None where the
    preview has no frame on that side (a state left at its first frame, entered at its last)."""

    seam_in: float | None
    seam_out: float | None
    crossfade_in: float | None
    crossfade_out: float | None

    @property
    def ok(self) -> bool:
        """Neither seam jumps further than the crossfade's (1e-5 rad of float32 slack)."""
        return all(a is None or a <= b + 1e-5 for a, b in
                   ((self.seam_in, self.crossfade_in), (self.seam_out, self.crossfade_out)))


def angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per row, the angle (rad) between quaternions (..., 4, scipy x y z w)."""
    return (Rotation.from_quat(a.reshape(-1, 4)).inv() * Rotation.from_quat(b.reshape(-1, 4))
            ).magnitude().reshape(a.shape[:-1])


def _sidecar(run_dir: Path, name: str) -> dict:
    return json.loads((run_dir / "clips" / name / "transition.json").read_text())


def _state_clip(run_dir: Path, state: str, rig: str):
    """A state of the run's resolved manifest and its clip on ``rig``."""
    from pipeline.clips import state_clip
    from pipeline.manifest import load_manifest

    st = load_manifest(run_dir / "manifest.resolved.toml").state(state)
    return st, state_clip(st, rig)


def _file_rot(run_dir: Path, state: str, rig: str, times: np.ndarray) -> np.ndarray | None:
    """(T, N, 4) the state's file animation's local rotations at clip ``times`` (s); a time
    before the clip's start wraps to its end when the animation loops (its first and last
    poses equal, as a cycle's or an idle's), else None."""
    from pipeline.export.on_source import file_offset

    st, clip = _state_clip(run_dir, state, rig)
    path, anim = split_ref(st.clip)
    skel = file_skeleton(path)

    def rot(t):
        return skel.local_pose(anim, np.asarray(t, float) + file_offset(clip)).rot

    if np.all(times >= -1e-9):
        return rot(times)
    ends = rot([0.0, clip.duration])
    if float(angles(ends[0], ends[1]).max()) > 1e-6:
        return None
    return rot(np.where(times < 0, times + clip.duration, times))


def seam_jumps(run_dir: str | Path, name: str) -> SeamJumps:
    """The seams of transition ``name``'s preview on the character (see the module doc): a
    state left at its first frame is met from its last when its animation loops (the preview
    shows nothing before it); a state entered at its last frame has nothing after it."""
    run_dir = Path(run_dir)
    meta = _sidecar(run_dir, name)
    fps, rig, n = float(meta["clip"]["fps"]), meta["clip"]["rig"], int(meta["clip"]["frames"])
    n_tail = int(round(meta["preview"]["source_tail_s"] * fps))
    n_head = int(round(meta["preview"]["target_head_s"] * fps))
    path = run_dir / "clips" / name / f"preview.{meta['skeleton']['formats'][0]}"
    rot = file_skeleton(path).local_pose(None, np.arange(n_tail + n + n_head) / fps).rot
    src, tgt = meta["source"], meta["target"]
    leave, enter = src["leave_time"], tgt["enter_time"]
    before = _file_rot(run_dir, src["state"], rig, np.array([leave - 1 / fps, leave]))
    first = rot[n_tail - 1] if n_tail else (before[0] if before is not None else None)
    after = _file_rot(run_dir, tgt["state"], rig, np.array([enter, enter + 1 / fps]))
    last = n_tail + n - 1
    return SeamJumps(
        float(angles(first, rot[n_tail]).max()) if first is not None else None,
        float(angles(rot[last], rot[last + 1]).max()) if n_head else None,
        float(angles(before[0], before[1]).max()) if first is not None else None,
        float(angles(after[0], after[1]).max()) if n_head else None)


def carried(run_dir: str | Path, name: str, n_frames: int, fps: float) -> np.ndarray:
    """(T, J) what the transition's file adds to its rig clip's hinge angles: the rig angles
    of the source's own pose (``source_skeleton.rig_angles``) less its clip's, running on from
    the leave time, blended into the target's, running up to the enter time, by the clip's
    quintic smoothstep (``source_skeleton.carried_beyond``); a composite through a still state
    does so on each of its two legs (``on_source.legs_of``)."""
    from pipeline.export.on_source import leg_poses, legs_of, state_frame
    from pipeline.export.source_skeleton import carried_beyond

    run_dir = Path(run_dir)
    meta = _sidecar(run_dir, name)
    rig = meta["clip"]["rig"]
    src, tgt = (_state_clip(run_dir, meta[r]["state"], rig)[0] for r in ("source", "target"))
    via = None
    if meta.get("via"):
        still = _state_clip(run_dir, meta["via"]["state"], rig)[0]
        via = {"clip": still.clip, "at": still.at, "bone_map": still.bone_map,
               "frame": meta["via"]["legs"][0]["frames"] - 1}
    frame = state_frame(src, rig)
    return carried_beyond(*leg_poses(frame, rig, legs_of(src, tgt, n_frames, via), fps))[:, 7:]


@dataclass(frozen=True)
class RoundTrip:
    """The largest errors (rad) of a transition's file read back against its rig clip plus
    ``carried``, over the mapped joints: ``free`` without the rig's limits, on every bone;
    ``kept`` with them, on the bones where the file stays within them (``clamped``: the
    others, whose angles, or a bone's above them, the file takes past a limit)."""

    free: float
    kept: float
    clamped: tuple[str, ...]


def round_trip(run_dir: str | Path, name: str, on_rig) -> RoundTrip:
    """Transition ``name``'s file on the character read back against ``on_rig`` (the
    transition's rig clip, e.g. its rig export read back)."""
    from pipeline.clips.bvh import load_bvh_clip
    from pipeline.clips.gltf import load_gltf_clip
    from pipeline.clips.retarget import rig_skeleton

    run_dir = Path(run_dir)
    fmt = _sidecar(run_dir, name)["skeleton"]["formats"][0]
    load = load_gltf_clip if fmt == "glb" else load_bvh_clip
    path = run_dir / "clips" / name / f"transition.{fmt}"
    free, kept = load(path, rig=on_rig.rig, limits=False), load(path, rig=on_rig.rig)
    sk = rig_skeleton(on_rig.rig)
    want = on_rig.qpos[:, 7:] + carried(run_dir, name, on_rig.n_frames, on_rig.fps)
    lo, hi = (np.concatenate([r[:, i] for r in sk.ranges[1:]]) for i in (0, 1))
    order = np.concatenate([sk.qidx[b] - 7 for b in range(1, len(sk.names))])
    past = np.zeros(want.shape[1], bool)
    past[order] = ((want[:, order] < lo - 1e-9) | (want[:, order] > hi + 1e-9)).any(axis=0)
    err_free, err_kept, clamped = 0.0, 0.0, []
    for b, bone in enumerate(sk.names[1:], 1):
        cols = sk.qidx[b]
        err_free = max(err_free, float(np.abs(free.qpos[:, cols] - want[:, cols - 7]).max()))
        if _below_past(sk, b, past):
            clamped.append(bone)
        else:
            err_kept = max(err_kept, float(np.abs(kept.qpos[:, cols] - want[:, cols - 7]).max()))
    return RoundTrip(err_free, err_kept, tuple(clamped))


def _below_past(sk, b: int, past: np.ndarray) -> bool:
    """Whether bone b or a bone above it has an angle past the limits (its import with them
    then differs by what they clamp, the bones below by what that moves)."""
    while b > 0:
        if past[sk.qidx[b] - 7].any():
            return True
        b = sk.parent[b]
    return False
