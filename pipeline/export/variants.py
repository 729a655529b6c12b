"""``export --variants``: the best clip of every schedule step, for the animator to pick one.

The thesis's future work: "generate several trajectories with slightly different goal parameter
values and let the animator pick". A schedule already makes them: one best clip per value of
the varied parameter. For every transition with schedule steps, ``export_variants`` writes, in
``clips/<transition>/variants/``, per (varied parameter, value) the best ``ok`` run's clip over
every schedule, sampler and repeat of that step (highest ``best_fitness``, then run order):

- ``<vary>=<value>.glb`` (and ``.bvh`` when asked), e.g. ``sigma.J=65.glb``, ``footsteps=2.glb``;
- ``<vary>=<value>.json``: the sidecar of ``transition.json`` (``sidecar.py``) plus
  ``"variant": {"vary", "value", "label"}`` and no preview.

Clips are made exactly as ``export_run`` makes ``transition.glb`` (same end treatment and cut,
``cut.py``: the sidecar's ``cut`` says where; the joint limits clamped). Files of an earlier export that are no longer a variant (a value taken
out of the schedule) are removed. The report shows the variants side by side with their
metrics (``reports.variants``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from pipeline.errors import PipelineError

VARIANTS = "variants"
ProgressFn = Callable[[int, int, str], None]  # (variants done, total, "<transition> <name>")


@dataclass(frozen=True)
class ExportedVariant:
    """One variant file set: transition, ``<vary>=<value>`` name, the run used, its files."""

    transition: str
    name: str
    run_id: str
    fitness: float
    files: dict[str, Path]


@dataclass
class VariantSummary:
    """What ``export_variants`` wrote; ``skipped``: (transition, name or "", reason)."""

    exported: list[ExportedVariant] = field(default_factory=list)
    skipped: list[tuple[str, str, str]] = field(default_factory=list)


def variant_name(vary: str, value: float) -> str:
    """``sigma.J=65``: the file stem of a variant (``:g`` formatting; names are file-safe)."""
    return f"{vary}={value:g}"


def variant_rows(runs) -> dict[str, dict[str, dict]]:
    """transition -> variant name -> its best ok run row, in schedule-step order; only
    transitions with schedule steps (``vary`` set)."""
    ok = runs[(runs.status == "ok") & (runs.best_path != "") & runs.best_fitness.notna()
              & (runs.vary != "")]
    out: dict[str, dict[str, dict]] = {}
    ordered = ok.sort_values(["best_fitness", "run_order"], ascending=[False, True])
    for row in ordered.to_dict("records"):
        if not math.isfinite(row["value"]):
            continue
        per = out.setdefault(str(row["transition"]), {})
        per.setdefault(variant_name(str(row["vary"]), float(row["value"])), row)
    # step order within a transition (the schedule's values as the manifest lists them)
    return {t: dict(sorted(v.items(), key=lambda kv: (kv[1]["schedule"], kv[1]["step"])))
            for t, v in sorted(out.items(), key=lambda kv: min(r["run_order"]
                                                                 for r in kv[1].values()))}


def export_variants(run_dir: str | Path, *, formats=("glb",), fps: float = 30.0,
                    bvh_scale: float = 100.0, end: str | None = None,
                    progress_fn: ProgressFn | None = None,
                    cut: str | None = None) -> VariantSummary:
    """Write every transition's variants (see the module docstring) into ``run_dir``; ``end``
    and ``cut`` as ``export_run``'s (None: the manifest's)."""
    from pipeline.export.run import _specs, check_formats, export_cut
    from pipeline.store import load_runs

    run_dir = Path(run_dir)
    formats = check_formats(formats)
    specs, manifest_end = _specs(run_dir)
    end, cut = end or manifest_end, cut or export_cut(run_dir)
    variants = variant_rows(load_runs(run_dir))
    summary = VariantSummary()
    total = sum(len(v) for v in variants.values())
    done = 0
    for transition, rows in variants.items():
        folder = run_dir / "clips" / transition / VARIANTS
        written: set[Path] = set()
        for name, row in rows.items():
            try:
                item = _export_variant(run_dir, folder, transition, name, row, specs, formats,
                                       fps, bvh_scale, end, cut)
                summary.exported.append(item)
                written.update(item.files.values())
            except PipelineError as exc:  # a clip file that moved, ...: report, go on
                summary.skipped.append((transition, name, str(exc)))
            done += 1
            if progress_fn is not None:
                progress_fn(done, total, f"{transition} {name}")
        _remove_stale(folder, written)
    return summary


def _export_variant(run_dir: Path, folder: Path, transition: str, name: str, row: dict,
                    specs: dict, formats: tuple[str, ...], fps: float, bvh_scale: float,
                    end: str, cut: str = "search") -> ExportedVariant:
    from pipeline.export.cut import choose_cut
    from pipeline.export.run import _encode
    from pipeline.export.sidecar import sidecar
    from pipeline.jobs import spec_from_json
    from pipeline.motion import build_problem
    from pipeline.store import atomic_write_bytes

    spec = specs.get(row["run_id"]) or spec_from_json(row["spec_json"])
    x = np.load(run_dir / row["best_path"], allow_pickle=False)
    problem = build_problem(spec)
    rollout = problem.simulate(np.asarray(x, dtype=float)[None])[0]
    chosen = choose_cut(problem, rollout, problem.score(rollout), fps=fps,
                        name=f"{transition} {name}", end=end, cut=cut)
    clip, clamped = chosen.clip, chosen.clamped
    on_source = _on_source(run_dir, spec, clip, row)
    encoded = {fmt: (on_source.encode("transition", fmt) if on_source and fmt in on_source.formats
                     else _encode(clip, fmt, bvh_scale)) for fmt in formats}
    files: dict[str, Path] = {}
    for fmt, data in encoded.items():
        path = folder / f"{name}.{fmt}"
        atomic_write_bytes(path, data)
        files[f"variant.{fmt}"] = path
    meta = sidecar(row, spec, clip, files, clamped=clamped, preview={}, bvh_scale=bvh_scale)
    if on_source:
        meta["skeleton"] = on_source.describe()
    meta["variant"] = {"vary": row["vary"], "value": float(row["value"]), "label": name}
    meta["cut"] = chosen.describe()
    files["variant.json"] = folder / f"{name}.json"
    atomic_write_bytes(files["variant.json"], (json.dumps(meta, indent=2) + "\n").encode())
    return ExportedVariant(transition, name, str(row["run_id"]), float(row["best_fitness"]),
                           files)


def _on_source(run_dir: Path, spec, clip, row: dict):
    """The variant on its character's skeleton when the run exports there (``on_source.py``),
    else None."""
    from pipeline.export.on_source import run_skeleton, source_encoder
    from pipeline.export.preview import preview_clip
    from pipeline.motion import build_problem

    if run_skeleton(run_dir) != "source":
        return None
    preview, segments = preview_clip(build_problem(spec), clip)
    return source_encoder(spec, clip, preview, segments,
                          names=(str(row["source"]), str(row["target"])))


def _remove_stale(folder: Path, written: set[Path]) -> None:
    """Variant files of an earlier export that this one did not write."""
    if not folder.is_dir():
        return
    for path in folder.iterdir():
        if path.is_file() and path.suffix in (".glb", ".bvh", ".json") and path not in written:
            path.unlink()
