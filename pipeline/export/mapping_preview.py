"""``clip-info FILE --preview OUT.glb``: the imported animation, to check the retarget by eye.

Writes, before any long run:

- ``OUT.glb``: the animation as imported, on the rig (what the simulation starts from);
- ``OUT.source.glb`` (a glTF file) or ``OUT.source.bvh`` (a BVH file): the same rig motion
  written back on the file's own skeleton by the source-skeleton export (``source_skeleton.py``)
  *without* its residuals, so the mapped joints show only what the rig carries (a clamped
  shoulder, a knee's lost swing show up as differences from the file's own animation), the
  unmapped ones (fingers, toes...) the file's own motion.

Both are written atomically, the second only when the first is.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def preview_paths(out: str | Path, fmt: str) -> tuple[Path, Path]:
    """(rig file, source-skeleton file) for ``--preview OUT`` and the source's format."""
    out = Path(out)
    stem = out.with_suffix("") if out.suffix.lower() == ".glb" else out
    return stem.with_suffix(".glb"), Path(f"{stem}.source.{'glb' if fmt == 'gltf' else 'bvh'}")


def write_mapping_preview(path: str, animation: str | None, clip, out: str | Path, *,
                          bone_map: dict[str, str] | None = None) -> list[Path]:
    """Write the previews of ``clip`` (the file's animation imported on the rig); their paths."""
    from pipeline.export.glb import glb_bytes
    from pipeline.export.source_files import source_bvh_text, source_glb_bytes
    from pipeline.clips.grounding import ground_offset
    from pipeline.export.source_skeleton import reconstruct, source_frame
    from pipeline.store import atomic_write_bytes

    frame = source_frame(path, animation, clip.rig, tuple(sorted((bone_map or {}).items())))
    rig_path, source_path = preview_paths(out, frame.skel.fmt)
    offset = (1.0 / clip.notes["source"]["fps"]
              if clip.notes["retarget"].get("dropped_first_frame") else 0.0)
    times = np.arange(clip.n_frames) / clip.fps + offset
    fill = frame.skel.local_pose(animation, times)
    pose, _ = reconstruct(frame, clip.qpos, fill, ground_offset(clip, times - offset))
    name = f"{clip.name} (rig motion)"
    data = (source_glb_bytes(frame.skel, [(name, pose)], clip.fps) if frame.skel.fmt == "gltf"
            else source_bvh_text(frame.skel, pose, clip.fps).encode())
    atomic_write_bytes(rig_path, glb_bytes(clip))
    atomic_write_bytes(source_path, data)
    return [rig_path, source_path]
