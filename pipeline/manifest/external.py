"""What the manifest checks against other packages: clip references, files, sampler options.

These are the only places the manifest layer looks outside itself. Each degrades gracefully when
the other package is not installed yet (it then checks what it can: files exist, names look right).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from pipeline.errors import ConfigError, ManifestError, PipelineError, suggest
from pipeline.manifest.reader import Table
from pipeline.paths import builtin_clips_dir

CLIP_SUFFIXES = (".toml", ".bvh", ".glb", ".gltf")
FALLBACK_BUILTINS = ("stand", "crouch", "walk")


def builtin_clip_names() -> tuple[str, ...]:
    """Names accepted as ``clip = "<name>"`` without a file path."""
    try:
        from pipeline.clips import builtin_clip_names as names  # type: ignore[attr-defined]

        return tuple(names())
    except (ImportError, AttributeError):
        pass
    found = {p.stem for p in builtin_clips_dir().glob("*.toml")} if builtin_clips_dir().is_dir() \
        else set()
    return tuple(sorted(found | set(FALLBACK_BUILTINS)))


def is_file_ref(ref: str) -> bool:
    """A clip reference naming a file (has a '/' or a known suffix) rather than a built-in."""
    path = ref.split("#", 1)[0]
    return "/" in path or "\\" in path or path.lower().endswith(CLIP_SUFFIXES)


def resolve_clip_ref(t: Table, base: Path) -> str:
    """``t['clip']`` as a built-in name or an absolute path (``#Anim`` kept); checks existence."""
    ref = t.string("clip", expected="a built-in clip name or a clip file path")
    if not is_file_ref(ref):
        names = builtin_clip_names()
        if ref not in names:
            raise t.error(f"unknown built-in clip {ref!r}{suggest(ref, names)}; built-ins: "
                          f"{', '.join(names)} (or give a .toml/.bvh/.glb file path)", "clip")
        return ref
    path, _, anim = ref.partition("#")
    full = (base / path).resolve()
    if not full.is_file():
        raise t.error(f"clip file not found: {full}", "clip")
    return f"{full}#{anim}" if anim else str(full)


def resolve_file(t: Table, key: str, base: Path, *, what: str) -> str:
    """``t[key]`` as an absolute path to an existing file."""
    full = (base / t.string(key, expected=f"a {what} path")).resolve()
    if not full.is_file():
        raise t.error(f"{what} not found: {full}", key)
    return str(full)


def sampler_option_names() -> tuple[str, ...] | None:
    """Fields of ``pipeline.samplers.SamplerConfig`` a manifest's ``[sampler]`` table may set, or
    None when the sampler package is not available (then any numeric option passes)."""
    try:
        from pipeline.samplers import SamplerConfig  # type: ignore[attr-defined]
    except ImportError:
        return None
    if not dataclasses.is_dataclass(SamplerConfig):
        return None
    return tuple(f.name for f in dataclasses.fields(SamplerConfig)
                 if f.name not in ("n_random", "batch_size"))


def check_sampler_options(t: Table, options: list[tuple[str, float | int]]) -> None:
    """Build a SamplerConfig from ``options`` so a bad value fails at ``sampler.<key>``."""
    try:
        from pipeline.samplers import SamplerConfig  # type: ignore[attr-defined]
    except ImportError:
        return
    try:
        SamplerConfig.from_dict(dict(options))
    except ConfigError as exc:
        message = str(exc).split(": ", 1)[-1] if exc.field else str(exc)
        raise t.error(message, exc.field) from None


def check_clip_times(manifest) -> None:
    """Load every state's clip and check its time lies inside it (needs ``pipeline.clips``).

    Raises a ManifestError naming ``states.<name>.at`` or ``states.<name>.clip``.
    """
    try:
        from pipeline.clips import load_clip  # type: ignore[attr-defined]
    except ImportError:
        return
    for state in manifest.states:
        try:
            clip = load_clip(state.clip, rig=manifest.rig, base_dir=Path(manifest.base_dir),
                             bone_map=dict(state.bone_map) or None)
        except PipelineError as exc:
            raise ManifestError(f"cannot load clip: {exc}", field=f"states.{state.name}.clip",
                                source=manifest.source) from None
        duration = float(getattr(clip, "duration", math.inf))
        if not 0.0 <= state.at <= duration + 1e-9:
            raise ManifestError(f"time {state.at} s is outside the clip (0 .. {duration:.3f} s)",
                                field=f"states.{state.name}.at", source=manifest.source)
