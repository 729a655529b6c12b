"""BVH export of a clip on the rig.

- Frame: Y up, the character faces +Z, as the GLB (``skeleton.py``); lengths are metres times
  ``scale`` (default 100: **centimetres**, what Blender, MotionBuilder and most mocap tools
  expect; ``--bvh-scale 1`` writes metres).
- ``ROOT Hips`` has 6 channels, ``Xposition Yposition Zposition Yrotation Xrotation
  Zrotation``: its position channels are the Hips' world position (its OFFSET is 0 0 0, so
  readers that add the offset and readers that replace it agree).
- Every other bone has 3 rotation channels whose order and signs follow its hinges (each
  channel is one muscle axis of the rig; a knee's or elbow's last two channels stay 0).
- OFFSETs are the rig's rest offsets (T-pose); leaves end in an ``End Site`` at the tip of
  their geometry (top of the head, finger tips, toe tips).
- ``Frame Time`` is 1 / the clip's frame rate; angles are degrees, 6 decimals.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.clips.clip import Clip
from pipeline.errors import ConfigError
from pipeline.export.skeleton import bvh_rotations, export_skeleton, to_yup

DEFAULT_SCALE = 100.0  # file units per metre: centimetres


def _fmt(v) -> str:
    return " ".join(f"{x:.6f}" for x in v)


def _hierarchy(skel, scale: float) -> list[str]:
    lines = ["HIERARCHY"]
    children = skel.children

    def emit(b: int, depth: int) -> None:
        pad = "\t" * depth
        offset = np.zeros(3) if b == 0 else skel.offsets[b] * scale
        lines.append(f"{pad}{'ROOT' if b == 0 else 'JOINT'} {skel.names[b]}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}\tOFFSET {_fmt(offset)}")
        rot = " ".join(f"{a}rotation" for a in skel.bvh_orders[b])
        if b == 0:
            lines.append(f"{pad}\tCHANNELS 6 Xposition Yposition Zposition {rot}")
        else:
            lines.append(f"{pad}\tCHANNELS 3 {rot}")
        for c in children[b]:
            emit(c, depth + 1)
        if skel.end_sites[b] is not None:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{",
                          f"{pad}\t\tOFFSET {_fmt(skel.end_sites[b] * scale)}", f"{pad}\t}}"])
        lines.append(f"{pad}}}")

    emit(0, 0)
    return lines


def _order(skel) -> list[int]:
    """Bones in the depth-first order the hierarchy lists them (= channel order)."""
    out, children = [], skel.children

    def visit(b: int) -> None:
        out.append(b)
        for c in children[b]:
            visit(c)

    visit(0)
    return out


def bvh_text(clip: Clip, *, scale: float = DEFAULT_SCALE) -> str:
    """The BVH file for ``clip`` (Unix line endings). ``scale``: file units per metre."""
    if not (np.isfinite(scale) and scale > 0):
        raise ConfigError(f"BVH scale must be > 0 (file units per metre), got {scale}",
                          field="bvh_scale")
    skel = export_skeleton(clip.rig)
    rotations = bvh_rotations(clip, skel)
    columns = [to_yup(clip.qpos[:, :3]) * scale]
    columns += [rotations[b] for b in _order(skel)]
    frames = np.concatenate(columns, axis=1)
    lines = _hierarchy(skel, scale)
    lines += ["MOTION", f"Frames: {clip.n_frames}", f"Frame Time: {1.0 / clip.fps:.10g}"]
    lines += [_fmt(row) for row in frames]
    return "\n".join(lines) + "\n"


def write_bvh(clip: Clip, path: str | Path, *, scale: float = DEFAULT_SCALE) -> Path:
    """Write ``clip`` as BVH (not atomically; ``export_run`` writes atomically)."""
    path = Path(path)
    path.write_text(bvh_text(clip, scale=scale))
    return path
