"""Export: GLB and BVH writers, JSON sidecars, and ``export_run`` over a run directory.

- ``glb.glb_bytes(clips)`` / ``glb.write_glb``: binary glTF with a Mecanim-named skinned rig;
- ``bvh.bvh_text(clip, scale=100)`` / ``bvh.write_bvh``: BVH in centimetres by default;
- ``export_run(run_dir, ...)``: (re-)export every transition's best clip and a stitched
  preview into ``<run_dir>/clips/<transition>/`` (``pipeline.export.run``);
- ``validate.check_gltf(paths)``: the Khronos glTF-Validator (0 errors and 0 warnings).

Frames: files are Y up, +Z forward, metres (glTF) / centimetres (BVH); see ``skeleton.py``.
Heavy imports are deferred so ``import pipeline.export`` stays cheap.
"""

from __future__ import annotations

__all__ = ["ExportSummary", "export_run"]


def __getattr__(name: str):
    if name in __all__:
        from pipeline.export import run as _run

        return getattr(_run, name)
    raise AttributeError(f"module 'pipeline.export' has no attribute {name!r}")
