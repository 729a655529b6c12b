"""Manifest transition (+ one schedule value) -> ``TransitionSpec`` for the spacetime core."""

from __future__ import annotations

from dataclasses import replace

from pipeline.errors import ConfigError, ManifestError
from pipeline.manifest.model import SIGMA_PARAMS, Manifest, ScheduleDef, TransitionDef
from pipeline.motion.spec import ClipState, TransitionSpec


def base_spec(manifest: Manifest, tr: TransitionDef) -> TransitionSpec:
    """The transition's spec with no schedule value applied."""
    return with_props(manifest, tr, _bare_spec(manifest, tr))


def _bare_spec(manifest: Manifest, tr: TransitionDef) -> TransitionSpec:
    src, dst = manifest.state(tr.source), manifest.state(tr.target)
    s = tr.settings
    return TransitionSpec(
        source=ClipState(src.clip, src.at, src.bone_map),
        target=ClipState(dst.clip, dst.at, dst.bone_map),
        rig=manifest.rig,
        root_offset=tr.root_offset,
        heading=tr.heading,
        sigmas=s.sigmas,
        control_points=s.control_points,
        environment=manifest.environment,
        velocity_window=s.velocity_window,
        head_penalty=s.head_penalty,
        chest_penalty=s.chest_penalty,
        min_duration=s.min_duration,
        balance=s.balance,
        guess=s.guess,
        tail=s.tail,
        strength=s.strength,
    )


def with_props(manifest: Manifest, tr: TransitionDef, spec: TransitionSpec) -> TransitionSpec:
    """``spec`` in the scene of its source state's own boxes (``pipeline.motion.props``)."""
    from pipeline.motion.props import with_source_props

    boxes = manifest.state(tr.source).boxes
    if not boxes:
        return spec
    return replace(spec, environment=with_source_props(spec.environment, boxes))


def apply_value(spec: TransitionSpec, vary: str, value: float, footstep: float) -> TransitionSpec:
    """``spec`` with the schedule parameter ``vary`` set to ``value`` (see model.VARY_PARAMS)."""
    if vary in SIGMA_PARAMS:
        return spec.with_sigmas(spec.sigmas.with_value(vary.split(".", 1)[1], value))
    fwd, left = spec.root_offset
    if vary == "heading":
        return replace(spec, heading=value)
    if vary == "root_offset.forward":
        return replace(spec, root_offset=(value, left))
    if vary == "root_offset.left":
        return replace(spec, root_offset=(fwd, value))
    if vary == "footsteps":
        return replace(spec, root_offset=(value * footstep, left))
    raise ConfigError(f"unknown parameter {vary!r}", field="vary")


def step_specs(manifest: Manifest, tr: TransitionDef, schedule: ScheduleDef | None
               ) -> list[TransitionSpec]:
    """One spec per schedule step (a single spec when ``schedule`` is None).

    Raises a ManifestError naming the transition or schedule whose values make a bad spec.
    """
    where = "transitions" if schedule is None else f"schedules.{schedule.name}.values"
    try:
        spec = _bare_spec(manifest, tr)
        if schedule is None:
            return [with_props(manifest, tr, spec)]
        return [with_props(manifest, tr, apply_value(spec, schedule.vary, v, manifest.footstep))
                for v in schedule.values]
    except ManifestError:
        raise
    except ConfigError as exc:
        raise ManifestError(f"transition {tr.name!r}: {exc}", field=where,
                            source=manifest.source) from None
