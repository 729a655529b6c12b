"""Manifests: TOML files listing states, transitions, budgets and sweeps (docs/manifest.md).

``load_manifest(path, scale=1.0, budget_scale=1.0, repeats=None)`` reads and validates a manifest into a frozen ``Manifest``;
every error is a ``ManifestError`` naming the file, the key path and what was expected. The
format is documented in ``docs/manifest.md``. ``pipeline.jobs.expand`` turns a manifest into
chains of runs. Nothing here writes files.
"""

from __future__ import annotations

import math
from pathlib import Path

from pipeline.errors import ManifestError
from pipeline.manifest.external import check_clip_times
from pipeline.manifest.obstacles import check_start_poses
from pipeline.manifest.totals import check_totals
from pipeline.manifest.model import (
    CHAINED_SAMPLERS, SAMPLERS, SINGLE, VARY_PARAMS, Manifest, RunSettings, ScheduleDef,
    StateDef, TransitionDef,
)
from pipeline.manifest.parse import parse_manifest, read_toml
from pipeline.manifest.resolved import dumps_toml, fingerprint, to_dict
from pipeline.manifest.specs import step_specs

__all__ = [
    "CHAINED_SAMPLERS", "SAMPLERS", "SINGLE", "VARY_PARAMS", "Manifest", "RunSettings",
    "ScheduleDef", "StateDef", "TransitionDef", "dumps_toml", "fingerprint", "load_manifest",
    "to_dict",
]


def load_manifest(path: str | Path, *, scale: float = 1.0, budget_scale: float = 1.0,
                  repeats: int | None = None, check_clips: bool = True) -> Manifest:
    """Read, validate and (``scale`` != 1) scale a manifest.

    scale: multiplies budgets (samples), random samples and repeats, each rounded, >= 1.
    budget_scale: multiplies only budgets and random samples (after ``scale``).
    repeats: sets every schedule's and the defaults' repeats (after ``scale``; None: keep).
    check_clips: also load every clip to check the state times lie inside them (needs the
    clip package; skipped silently when it is not installed), and build the scene to check no
    obstacle intersects a start pose (``Manifest.warnings`` lists those allowed).
    """
    path = Path(path)
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise ManifestError(f"--scale must be a number > 0, got {scale!r}", source=str(path))
    if not (isinstance(budget_scale, (int, float)) and math.isfinite(budget_scale)
            and budget_scale > 0):
        raise ManifestError(f"--budget-scale must be a number > 0, got {budget_scale!r}",
                            source=str(path))
    if repeats is not None and not (isinstance(repeats, int) and repeats >= 1):
        raise ManifestError(f"--repeats must be a whole number >= 1, got {repeats!r}",
                            source=str(path))
    manifest = parse_manifest(read_toml(path), path).scaled(float(scale))
    manifest = manifest.budget_scaled(float(budget_scale))
    if repeats is not None:
        manifest = manifest.with_repeats(repeats)
    for tr in manifest.transitions:
        if tr.settings.random_samples > tr.settings.samples:  # only after an odd rounding
            raise ManifestError("random_samples exceeds samples after --scale/--budget-scale",
                                field=f"transitions.{tr.name}", source=manifest.source)
    check_totals(manifest)
    _check_specs(manifest)
    if check_clips:
        check_clip_times(manifest)
        if manifest.export_skeleton == "source":  # one character file, before any run
            from pipeline.clips.character import character_file

            character_file([(st.name, st.clip) for st in manifest.states],
                           source=manifest.source)
        manifest = check_start_poses(manifest)
    return manifest


def _check_specs(manifest: Manifest) -> None:
    """Build every (transition, schedule value) spec once so bad values fail before any run."""
    for tr in manifest.transitions:
        step_specs(manifest, tr, None)
    for sched in manifest.schedules:
        for name in sched.transitions:
            step_specs(manifest, manifest.transition(name), sched)
