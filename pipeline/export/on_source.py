"""Exporting a transition on its character's own skeleton (``[export] skeleton = "source"``).

``source_encoder(spec, clip, preview, segments)`` prepares, for one transition whose states
come from one character file, its frames on that file's skeleton (``source_skeleton.py``):

- ``transition``: the source animation from the leave time blended into the target animation up
  to the enter time (unmapped joints), the simulation elsewhere (``docs/export.md``);
- ``preview``: the source animation's own frames before the leave time, the transition, then
  the target animation's own frames after the enter time (their root moved and turned like the
  rig preview's).

It writes GLB for a glTF character and BVH for a BVH character (``source_files.py``); the other
format stays on the rig. ``state_pose`` gives a state's whole animation for ``library.glb``.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.clips import load_clip
from pipeline.clips.grounding import ground_offset
from pipeline.clips.character import DEFAULT_SKELETON, SKELETONS, character_file, split_ref
from pipeline.export.file_skeleton import LocalPose
from pipeline.export.source_skeleton import (
    SourceFrame, StatePose, rig_angles, smooth_weight, source_frame, source_pose,
)


def run_skeleton(run_dir: str | Path) -> str:
    """A run directory's ``[export] skeleton`` (the default for an older run directory)."""
    try:
        data = tomllib.loads((Path(run_dir) / "manifest.resolved.toml").read_text())
    except (OSError, ValueError):
        return DEFAULT_SKELETON
    value = data.get("export", {}).get("skeleton", DEFAULT_SKELETON)
    return value if value in SKELETONS else DEFAULT_SKELETON


def _state_clip(state, rig: str):
    return load_clip(state.clip, rig=rig, bone_map=dict(state.bone_map) or None)


def file_offset(clip) -> float:
    """File time minus clip time: a BVH's dropped lead-in frame (docs/clips.md)."""
    if clip.notes.get("retarget", {}).get("dropped_first_frame"):
        return 1.0 / clip.notes["source"]["fps"]
    return 0.0


def state_pose(frame: SourceFrame, state, rig: str, times: np.ndarray) -> StatePose:
    """The state's file animation and its rig clip at clip ``times`` (s, clamped to it), with
    the rig angles of the file's own pose beyond the clip's (``rig_angles``)."""
    clip = _state_clip(state, rig)
    t = np.clip(times, 0.0, clip.duration)
    qpos = np.array([clip.sample(float(x)) for x in t])
    local = frame.skel.local_pose(split_ref(state.clip)[1], t + file_offset(clip))
    beyond = np.zeros_like(qpos)
    beyond[:, 7:] = rig_angles(frame, local) - qpos[:, 7:]
    return StatePose(local, qpos, ground_offset(clip, t), beyond)


def state_frame(state, rig: str) -> SourceFrame:
    """The relation of the state's character file to ``rig`` (``source_frame``)."""
    path, anim = split_ref(state.clip)
    return source_frame(path, anim, rig, tuple(state.bone_map))


@dataclass(frozen=True, eq=False)
class SourceEncoder:
    """A transition's transition and preview poses on its character's skeleton."""

    frame: SourceFrame
    poses: dict[str, LocalPose]
    fps: float
    names: dict[str, str]  # label -> animation name (the clips' names, as on the rig)

    @property
    def formats(self) -> tuple[str, ...]:
        """The formats written on the character: its own."""
        return ("glb",) if self.frame.skel.fmt == "gltf" else ("bvh",)

    def encode(self, label: str, fmt: str) -> bytes:
        from pipeline.export.source_files import source_bvh_text, source_glb_bytes

        pose = self.poses[label]
        if fmt == "glb":
            return source_glb_bytes(self.frame.skel, [(self.names[label], pose)], self.fps)
        return source_bvh_text(self.frame.skel, pose, self.fps).encode()

    def describe(self) -> dict:
        """The sidecar's ``skeleton`` entry."""
        return {"kind": "source", "file": Path(self.frame.skel.path).name,
                "joints": self.frame.skel.n_joints, "formats": list(self.formats),
                "mapped": {b: self.frame.skel.names[j] for b, j in self.frame.idx.items()}}


def source_encoder(spec, clip, preview, segments: dict[str, float], *, names=("source", "target")
                   ) -> SourceEncoder:
    """The poses of ``clip`` (the transition) and ``preview`` on the states' character."""
    character_file([(names[0], spec.source.clip), (names[1], spec.target.clip)])
    frame = state_frame(spec.source, clip.rig)
    fps, T, D = clip.fps, clip.n_frames, clip.duration
    k = np.arange(T) / fps
    w = smooth_weight(T)
    leave, enter = spec.source.at, spec.target.at
    poses = {"transition": source_pose(frame, clip.qpos, *_pair(frame, spec, clip.rig, leave + k,
                                                                enter - D + k), w)}
    n_tail = int(round(segments["source_tail_s"] * fps))
    n_head = preview.n_frames - n_tail - T
    src_t = np.concatenate([leave - (n_tail - np.arange(n_tail)) / fps, leave + k,
                            np.full(n_head, leave + D)])
    tgt_t = np.concatenate([np.full(n_tail, enter - D), enter - D + k,
                            enter + (1 + np.arange(n_head)) / fps])
    w_all = np.concatenate([np.zeros(n_tail), w, np.ones(n_head)])
    poses["preview"] = source_pose(frame, preview.qpos, *_pair(frame, spec, clip.rig, src_t,
                                                               tgt_t), w_all)
    return SourceEncoder(frame, poses, fps, {"transition": clip.name, "preview": preview.name})


def _pair(frame, spec, rig, src_t, tgt_t) -> tuple[StatePose, StatePose]:
    return state_pose(frame, spec.source, rig, src_t), state_pose(frame, spec.target, rig, tgt_t)


def library_base(states, rig: str, fps: float) -> tuple[dict, bytes, list, list]:
    """The character's document with a ``state:<name>`` animation per state (the state's
    whole file animation at ``fps``); (doc, blob, [(state, duration)], missing states)."""
    from pipeline.errors import PipelineError
    from pipeline.export.source_files import character_document

    frame = state_frame(states[0], rig)
    clips, done, missing = [], [], []
    for st in states:
        try:
            clip = _state_clip(st, rig)
            n = int(np.floor(clip.duration * fps + 1e-9)) + 1
            times = np.minimum(np.arange(n) / fps, clip.duration) + file_offset(clip)
            clips.append((f"state:{st.name}",
                          frame.skel.local_pose(split_ref(st.clip)[1], times)))
            done.append((st, (n - 1) / fps))
        except PipelineError as exc:
            missing.append({"name": st.name, "reason": str(exc)})
    doc, blob = character_document(frame.skel, clips, fps)
    return doc, blob, done, missing
