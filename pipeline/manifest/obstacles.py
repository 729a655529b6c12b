"""Obstacles against the start poses: refused when they intersect one (or warned, if allowed).

Every source state of a transition is where a simulation starts; ``check_start_poses`` places
the rig in each such pose and asks ``pipeline.motion.overlap`` which boxes and meshes it cuts
through. Without ``[environment] allow_start_overlap`` that is a ManifestError naming the
obstacle; with it, a warning on the returned manifest. Building the scene also loads every
mesh, so a mesh that cannot be read (or is too big) is refused here, not in every worker.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from pipeline.errors import ConfigError, ManifestError, PipelineError
from pipeline.manifest.model import Manifest


def check_start_poses(manifest: Manifest) -> Manifest:
    """``manifest``, with a warning per overlap when the manifest allows them.

    Raises a ManifestError naming ``environment.boxes[i]`` / ``environment.meshes[i]`` /
    ``states.NAME.boxes[i]`` (a source state's own props, ``pipeline.motion.props``; or a
    mesh's ``path``) otherwise. Needs the clip and motion packages; a no-op without obstacles.
    """
    env = manifest.environment
    sources = dict.fromkeys(tr.source for tr in manifest.transitions)
    if not env.boxes and not env.meshes and not any(manifest.state(n).boxes for n in sources):
        return manifest
    from pipeline.clips import load_clip
    from pipeline.motion.overlap import pose_overlaps

    warnings = list(manifest.warnings)
    for name in sources:
        state = manifest.state(name)
        try:
            clip = load_clip(state.clip, rig=manifest.rig, base_dir=Path(manifest.base_dir),
                             bone_map=dict(state.bone_map) or None)
            # the state's own props stand where it starts (pipeline.motion.props)
            scene = replace(env, boxes=env.boxes + state.boxes)
            hits = [_own_key(k, len(env.boxes), name)
                    for k in pose_overlaps(manifest.rig, scene, clip.sample(state.at))]
        except ConfigError as exc:
            raise _as_manifest_error(exc, manifest) from None
        except PipelineError as exc:
            raise ManifestError(f"cannot check the obstacles: {exc}", field="environment",
                                source=manifest.source) from None
        for key in hits:
            what = (f"overlaps the character's start pose (state {name!r} at {state.at:g} s); "
                    "move it, or set environment.allow_start_overlap = true to run anyway")
            if not manifest.allow_start_overlap:
                raise ManifestError(what, field=key, source=manifest.source)
            warnings.append(f"{manifest.source}: {key} overlaps the character's start pose "
                            f"(state {name!r} at {state.at:g} s; allowed: "
                            f"{manifest.allow_start_overlap})")
    return replace(manifest, warnings=tuple(warnings))


def _own_key(key: str, n_scene: int, state: str) -> str:
    """``environment.boxes[i]`` past the manifest's own boxes -> ``states.NAME.boxes[j]``."""
    prefix = "environment.boxes["
    if key.startswith(prefix) and int(key[len(prefix):-1]) >= n_scene:
        return f"states.{state}.boxes[{int(key[len(prefix):-1]) - n_scene}]"
    return key


def _as_manifest_error(exc: ConfigError, manifest: Manifest) -> ManifestError:
    """A scene error (a mesh file that cannot be read or is too big) at the manifest's key."""
    message = exc.message if exc.source is None else f"{exc.source}: {exc.message}"
    return ManifestError(message, field=exc.field or "environment", source=manifest.source)
