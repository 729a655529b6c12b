"""The whole manifest's size, checked before anything is expanded (``pipeline.limits``).

``load_manifest`` parses each value against its own bound; this checks what only the whole
manifest (after ``--scale``) knows: budgets and repeats a scale pushed past their bounds, and
the total runs and evaluations, counted arithmetically so that even an absurd manifest is
refused in microseconds instead of being expanded run by run.
"""

from __future__ import annotations

from pipeline.errors import ManifestError
from pipeline.limits import MAX_EVALUATIONS, MAX_REPEATS, MAX_RUNS, MAX_SAMPLES, over
from pipeline.manifest.model import Manifest


def run_counts(manifest: Manifest) -> tuple[int, int]:
    """(runs, evaluations) the manifest expands to (what ``pipeline.jobs.expand`` makes)."""
    runs = evaluations = 0
    for tr in manifest.transitions:
        covering = [s for s in manifest.schedules if tr.name in s.transitions]
        plans = [(len(s.samplers), s.repeats, len(s.values)) for s in covering] or \
            [(len(manifest.samplers), manifest.repeats, 1)]
        for samplers, repeats, steps in plans:
            n = samplers * repeats * steps
            runs += n
            evaluations += n * tr.settings.samples
    return runs, evaluations


def check_totals(manifest: Manifest) -> None:
    """Raise a ManifestError naming the first bound the (scaled) manifest exceeds."""
    sizes = [f"--scale {manifest.scale:g}"] if manifest.scale != 1 else []
    sizes += [f"--budget-scale {manifest.budget_scale:g}"] if manifest.budget_scale != 1 else []
    sizes += [f"--repeats {manifest.repeats_set}"] if manifest.repeats_set else []
    scaled = f" after {' '.join(sizes)}" if sizes else ""

    def fail(message: str, field: str | None) -> ManifestError:
        return ManifestError(message + scaled, field=field, source=manifest.source)

    for tr in manifest.transitions:
        if tr.settings.samples > MAX_SAMPLES:
            raise fail(over(tr.settings.samples, MAX_SAMPLES, "evaluations per run"),
                       f"transitions.{tr.name}.samples")
    for i, sched in enumerate(manifest.schedules):
        if sched.repeats > MAX_REPEATS:
            raise fail(over(sched.repeats, MAX_REPEATS, "repeats"), f"schedules[{i}].repeats")
    if manifest.repeats > MAX_REPEATS:
        raise fail(over(manifest.repeats, MAX_REPEATS, "repeats"), "defaults.repeats")
    runs, evaluations = run_counts(manifest)
    how = "(transitions x samplers x repeats x schedule values)"
    if runs > MAX_RUNS:
        raise fail(f"the manifest expands to {runs:,} runs {how}, above the limit of "
                   f"{MAX_RUNS:,} runs", None)
    if evaluations > MAX_EVALUATIONS:
        raise fail(f"the manifest expands to {evaluations:,} evaluations (runs x samples), "
                   f"above the limit of {MAX_EVALUATIONS:,}", None)
