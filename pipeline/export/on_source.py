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
from pipeline.export.via import VIA_POSE
from pipeline.export.source_skeleton import (
    SourceFrame, StatePose, join_poses, rig_angles, smooth_weight, source_frame, source_pose,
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


@dataclass(frozen=True)
class Leg:
    """A stretch of a clip on the character: ``frames`` frames from ``source`` (running on from
    ``leave``, s) into ``target`` (running up to ``enter``, s); states are anything with
    ``clip`` and ``bone_map`` (a manifest state, a ``ClipState``)."""

    source: object
    leave: float
    target: object
    enter: float
    frames: int


def legs_of(source, target, n_frames: int, via: dict | None = None) -> list[Leg]:
    """The legs of a transition clip of ``n_frames`` frames from state ``source`` (at its
    ``at``) to ``target``: one, or two sharing the frame where a composite passes a still
    state (``via``: {"clip", "at", "bone_map", "frame"}, ``pipeline.export.via``)."""
    if not via:
        return [Leg(source, source.at, target, target.at, n_frames)]
    from pipeline.motion.spec import ClipState

    still = ClipState(via["clip"], via["at"], tuple(tuple(p) for p in via["bone_map"]))
    k = int(via["frame"])
    return [Leg(source, source.at, still, still.at, k + 1),
            Leg(still, still.at, target, target.at, n_frames - k)]


def leg_poses(frame: SourceFrame, rig: str, legs: list[Leg], fps: float, *, n_tail: int = 0,
              n_head: int = 0) -> tuple[StatePose, StatePose, np.ndarray]:
    """Per frame, the source and target state poses and the weight ``w`` (``source_pose``)
    of ``legs`` played one after the other (their shared frames once), after ``n_tail``
    frames of the first source before its leave time (w = 0) and before ``n_head`` frames of
    the last target after its enter time (w = 1)."""
    pieces = []
    if n_tail:
        first = legs[0]
        pieces.append((first.source, first.leave - (n_tail - np.arange(n_tail)) / fps,
                       first.target, np.full(n_tail, first.enter - (first.frames - 1) / fps),
                       np.zeros(n_tail)))
    for i, leg in enumerate(legs):
        k = np.arange(leg.frames)[1 if i else 0:] / fps
        D = (leg.frames - 1) / fps
        pieces.append((leg.source, leg.leave + k, leg.target, leg.enter - D + k,
                       smooth_weight(leg.frames)[1 if i else 0:]))
    if n_head:
        last = legs[-1]
        pieces.append((last.source, np.full(n_head, last.leave + (last.frames - 1) / fps),
                       last.target, last.enter + (1 + np.arange(n_head)) / fps, np.ones(n_head)))
    src = join_poses([state_pose(frame, a, rig, ta) for a, ta, _, _, _ in pieces])
    tgt = join_poses([state_pose(frame, b, rig, tb) for _, _, b, tb, _ in pieces])
    return src, tgt, np.concatenate([p[4] for p in pieces])


def source_encoder(spec, clip, preview, segments: dict[str, float], *, names=("source", "target")
                   ) -> SourceEncoder:
    """The poses of ``clip`` (the transition) and ``preview`` on the states' character; a
    composite through a still state (``VIA_POSE`` in the clip's notes) meets that state's own
    pose where it passes it."""
    character_file([(names[0], spec.source.clip), (names[1], spec.target.clip)])
    frame = state_frame(spec.source, clip.rig)
    legs = legs_of(spec.source, spec.target, clip.n_frames, clip.notes.get(VIA_POSE))
    n_tail = int(round(segments["source_tail_s"] * clip.fps))
    n_head = preview.n_frames - n_tail - clip.n_frames
    poses = {"transition": source_pose(frame, clip.qpos, *leg_poses(frame, clip.rig, legs,
                                                                    clip.fps)),
             "preview": source_pose(frame, preview.qpos,
                                    *leg_poses(frame, clip.rig, legs, clip.fps, n_tail=n_tail,
                                               n_head=n_head))}
    return SourceEncoder(frame, poses, clip.fps, {"transition": clip.name,
                                                  "preview": preview.name})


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
