"""``export_run``: (re-)export every transition's best clip from a run directory (docs/export.md).

For each transition, the run with the highest ``best_fitness`` among its ``ok`` runs (across
schedule steps and samplers) is chosen; a transition with several (repeats, retries) ships
the first of them, by fitness, whose clip is physics better, else the best by verdict
(``choice.py``). Its problem is rebuilt from the run directory's
``manifest.resolved.toml`` (expanded with ``pipeline.jobs`` and matched by run id; the row's
``spec_json`` is the fallback when the ids differ, e.g. after a version change), its best vector
``best/<run_id>.npy`` is simulated again, and ``clip_of_rollout`` cuts and blends it so the
clip ends exactly on the target's pose, with the end treatment the manifest's ``[export] end``
names (``--end`` overrides it; ``pipeline.clipend``). The clip is then measured
against the crossfade and given its verdict (``pipeline.quality.motion``): where the physics
clip loses (*crossfade better*: it falls, is a hard cut, or beats the crossfade on nothing) the
inertialized crossfade ships in its place (``fallback.py``). Written, atomically, to
``clips/<transition>/``:

- ``transition.glb``, ``transition.bvh``: the clip that ships;
- ``preview.glb``, ``preview.bvh``: source tail + transition + target head (``preview.py``);
- ``transition.json``: the sidecar (``sidecar.py``) with the quality record: the verdict, each
  check with its value and limit, the metrics of the unblended, exported and crossfade motions,
  and ``"shipped": "physics" | "crossfade"`` (``pipeline.quality.record``).

A transition whose runs all ended ``no_transition`` (``pipeline.motion.run_status``: the best is
no better than a hard cut) has no physics clip: it ships the inertialized crossfade (0.5 s),
its sidecar with ``"status": "no_transition"``, the reason and ``"shipped": "crossfade"``, so an
engine still has a playable graph and a studio's import script sees why.

With GLB asked, ``clips/library.glb`` and ``clips/graph.json`` then hold the whole graph for an
engine (``library.py``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from pipeline.errors import ConfigError, PipelineError, StoreError

FORMATS = ("glb", "bvh")
ProgressFn = Callable[[int, int, str], None]  # (transitions done, total, transition name)


@dataclass(frozen=True)
class ExportedTransition:
    """One exported transition: its folder, the files written (kind -> path), the run used."""

    transition: str
    run_id: str
    folder: Path
    files: dict[str, Path]
    fitness: float
    shipped: str = "physics"  # which clip the files hold: "physics" or "crossfade"
    via: str = ""  # the still state a composite passes through (via.py), "" for none


@dataclass
class ExportSummary:
    """What ``export_run`` wrote; ``skipped`` lists (transition, reason) for transitions with
    no ok run or whose export failed (e.g. a clip file that moved since the run);
    ``no_transition`` names the exported transitions whose runs found no transition (they ship
    the crossfade)."""

    run_dir: Path
    exported: list[ExportedTransition] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)
    library: Path | None = None  # clips/library.glb (with clips/graph.json), when GLB is asked
    no_transition: list[str] = field(default_factory=list)  # runs found no transition
    via: list[str] = field(default_factory=list)  # shipped through a still state (via.py)

    @property
    def failed(self) -> list[tuple[str, str]]:
        """The skipped transitions that are failures (a transition whose runs found no
        transition is a recorded outcome, exported with its crossfade, never one of them)."""
        return [(n, r) for n, r in self.skipped if n not in self.no_transition]


def check_formats(formats) -> tuple[str, ...]:
    out = tuple(dict.fromkeys(f.strip().lower() for f in formats if f.strip()))
    bad = [f for f in out if f not in FORMATS]
    if bad or not out:
        raise ConfigError(f"unknown export format(s) {', '.join(bad) or '(none)'}; expected "
                          f"{', '.join(FORMATS)}", field="--format")
    return out


def best_rows(runs) -> tuple[dict[str, list[dict]], list[tuple[str, str]]]:
    """transition -> its ok run rows, best fitness first (``choice.ranked_rows``); plus
    (transition, reason) for those without one."""
    from pipeline.export.choice import ranked_rows

    best, skipped = {}, []
    for name, group in runs.groupby("transition", sort=False):
        ok = ranked_rows(group)
        if not ok:
            none = best_no_transition(group)
            skipped.append((str(name), f"no transition: {none['reason']}" if none else
                            "no run finished ok"))
            continue
        best[str(name)] = ok
    return best, skipped


def best_no_transition(group) -> dict | None:
    """The highest-fitness ``no_transition`` row of one transition's runs (None if none)."""
    from pipeline.motion.run_status import RUN_NO_TRANSITION

    rows = group[group.status == RUN_NO_TRANSITION]
    if rows.empty:
        return None
    return rows.sort_values(["best_fitness", "run_order"], ascending=[False, True],
                            na_position="last").iloc[0].to_dict()


def _export_no_transition(run_dir: Path, runs, name: str, specs: dict, formats, fps: float,
                          bvh_scale: float, skeleton: str = "rig"
                          ) -> ExportedTransition | None:
    """The shipped crossfade of a transition whose runs found no transition (see the module
    docstring); None if none of its runs ended ``no_transition`` (nothing finished at all)."""
    from pipeline.export.fallback import fallback_clip
    from pipeline.jobs import spec_from_json
    from pipeline.motion import build_problem
    from pipeline.quality.record import no_transition_record

    row = best_no_transition(runs[runs.transition == name])
    if row is None:
        return None
    problem = build_problem(specs.get(row["run_id"]) or spec_from_json(row["spec_json"]))
    fb = fallback_clip(problem, name, fps=fps)
    record = no_transition_record(fb.crossfade, fb.blend)
    extra = {"status": "no_transition", "reason": row.get("reason", ""), **record}
    return _write(run_dir, name, row, problem, fb.clip, fb.clamped, formats, bvh_scale, extra,
                  skeleton)


def _specs(run_dir: Path) -> tuple[dict, str]:
    """run_id -> TransitionSpec from the resolved manifest ({} if it cannot be expanded), and
    the manifest's end treatment."""
    from pipeline.jobs import all_runs, expand
    from pipeline.manifest import load_manifest

    path = run_dir / "manifest.resolved.toml"
    if not path.is_file():
        raise StoreError(f"{run_dir} is not a run directory (no manifest.resolved.toml)")
    try:
        manifest = load_manifest(path, check_clips=False)
    except PipelineError:  # e.g. a clip file moved since the run: rows' spec_json will do
        return {}, export_end(run_dir)
    return {job.run_id: job.spec for job in all_runs(expand(manifest))}, manifest.export_end


def export_end(run_dir: str | Path) -> str:
    """The end treatment of a run directory's manifest (``[export] end``), read without
    loading any clip; the default when the manifest does not say (an older run directory)."""
    from pipeline.clipend.options import END_TREATMENTS
    from pipeline.defaults import END

    return export_setting(run_dir, "end", END, END_TREATMENTS)


def export_cut(run_dir: str | Path) -> str:
    """Where a run directory's manifest cuts exported clips (``[export] cut``,
    ``pipeline.export.cut``); the default when the manifest does not say."""
    from pipeline.clipend.options import CUTS
    from pipeline.defaults import CUT

    return export_setting(run_dir, "cut", CUT, CUTS)


def export_setting(run_dir: str | Path, key: str, default: str, valid) -> str:
    """``[export] key`` of the run directory's resolved manifest, read without loading any
    clip; ``default`` when it is missing or not one of ``valid``."""
    import tomllib

    try:
        data = tomllib.loads((Path(run_dir) / "manifest.resolved.toml").read_text())
    except (OSError, ValueError):
        return default
    value = data.get("export", {}).get(key, default) if isinstance(data, dict) else ""
    return value if value in valid else default


def export_run(run_dir: str | Path, *, formats=FORMATS, fps: float = 30.0,
               bvh_scale: float = 100.0, end: str | None = None,
               progress_fn: ProgressFn | None = None, skeleton: str | None = None,
               cut: str | None = None, workers: int | None = None) -> ExportSummary:
    """Export every transition of ``run_dir`` into ``run_dir/clips/<transition>/``.

    formats: any of "glb", "bvh"; fps: export frame rate (Hz); bvh_scale: BVH units per metre
    (100 = centimetres); end: the end treatment ("planted", "inertialize", "linear"; None: the
    manifest's). skeleton: "rig" or "source" (None: the manifest's ``[export] skeleton``;
    ``on_source.py``). cut: "search" or "fitness" (None: the manifest's ``[export] cut``;
    ``cut.py``). workers: processes exporting transitions side by side (None: one per core;
    ``pipeline.parallel``: the files are the same for any number). Raises StoreError when
    ``run_dir`` is not a run directory.
    """
    from pipeline.clipend.options import CUTS, END_TREATMENTS
    from pipeline.parallel import check_workers
    from pipeline.store import load_runs

    run_dir = Path(run_dir)
    formats = check_formats(formats)
    if not (math.isfinite(fps) and fps > 0):
        raise ConfigError(f"--fps must be > 0, got {fps}", field="--fps")
    if end is not None and end not in END_TREATMENTS:
        raise ConfigError(f"expected one of {', '.join(END_TREATMENTS)}, got {end!r}",
                          field="--end")
    if cut is not None and cut not in CUTS:
        raise ConfigError(f"expected one of {', '.join(CUTS)}, got {cut!r}", field="--cut")
    workers = check_workers(workers)
    specs, manifest_end = _specs(run_dir)
    end, cut = end or manifest_end, cut or export_cut(run_dir)
    skeleton = _check_skeleton(run_dir, skeleton)  # before anything is written
    runs = load_runs(run_dir)
    best, skipped = best_rows(runs)
    summary = ExportSummary(run_dir)
    for name, reason in skipped:
        try:
            done = _export_no_transition(run_dir, runs, name, specs, formats, fps, bvh_scale,
                                         skeleton)
        except PipelineError as exc:  # a missing clip file, ...
            done, reason = None, f"{reason}; its crossfade failed: {exc}"
        if done is None:
            summary.skipped.append((name, reason))
        else:
            summary.exported.append(done)
            summary.no_transition.append(name)
    from pipeline.parallel import map_ordered

    from pipeline.export.choice import judged_key, read_judged

    judged = read_judged(run_dir, judged_key(end=end, cut=cut, fps=fps))  # the gate's
    tasks = [(run_dir, name, rows, {r["run_id"]: specs[r["run_id"]] for r in rows
                                    if r["run_id"] in specs},
              formats, fps, bvh_scale, end, skeleton, cut,
              {r["run_id"]: judged[r["run_id"]] for r in rows if r["run_id"] in judged})
             for name, rows in best.items()]
    done = map_ordered(_export_task, tasks, workers=workers,
                       progress_fn=None if progress_fn is None else
                       (lambda k, n, task: progress_fn(k, n, task[1])))
    for task, (exported, error) in zip(tasks, done):
        if error is not None:  # a missing clip file, ...: report it, the rest are exported
            summary.skipped.append((task[1], str(error)))
        else:
            summary.exported.append(exported)
    _ship_via(run_dir, summary, best, specs, formats, fps, bvh_scale, end, skeleton, cut)
    if "glb" in formats:  # the whole graph in one file for an engine (library.py)
        from pipeline.export.library import write_library

        summary.library = write_library(run_dir, summary.exported, summary.skipped, fps=fps,
                                        skeleton=skeleton)
    return summary


def _ship_via(run_dir: Path, summary: ExportSummary, best: dict, specs: dict, formats,
              fps: float, bvh_scale: float, end: str, skeleton: str, cut: str) -> None:
    """Out of or into a seat, the composite through a still state where it wins (``via.py``):
    its files replace the one-step clip's; not when the manifest says ``[export] via = false``."""
    from pipeline.export.via import read_metas, ship_via, via_enabled

    if not via_enabled(run_dir):
        return

    def write(name, row, problem, clip, clamped, extra):
        return _write(run_dir, name, row, problem, clip, clamped, formats, bvh_scale, extra,
                      skeleton)

    done = ship_via(run_dir, read_metas(summary.exported), best, specs, fps=fps, end=end,
                    cut=cut, write=write)
    summary.exported = [done.get(e.transition, e) for e in summary.exported]
    summary.via = sorted(done)


def _check_skeleton(run_dir: Path, skeleton: str | None) -> str:
    """The skeleton to export on, checked: "source" needs every state on one character."""
    from pipeline.clips.character import SKELETONS, character_file
    from pipeline.export.on_source import run_skeleton

    skeleton = skeleton or run_skeleton(run_dir)
    if skeleton not in SKELETONS:
        raise ConfigError(f"expected one of {', '.join(SKELETONS)}, got {skeleton!r}",
                          field="--skeleton")
    if skeleton == "source":
        from pipeline.export.library import resolved_states

        states = resolved_states(run_dir)[2]
        character_file([(st.name, st.clip) for st in states],
                       source=str(run_dir / "manifest.resolved.toml"))
    return skeleton


def _export_task(task: tuple) -> ExportedTransition:
    """One transition's export in a worker process (``pipeline.parallel.map_ordered``)."""
    return _export_one(*task)


def _export_one(run_dir: Path, name: str, rows: list[dict], specs: dict,
                formats: tuple[str, ...], fps: float, bvh_scale: float, end: str,
                skeleton: str = "rig", cut: str = "search",
                judged: dict | None = None) -> ExportedTransition:
    """Simulate the transition's runs again (``choice.choose_run``; ``judged``: the kept
    judgements of its runs), measure their clips, and write the clip that ships."""
    from pipeline.export.choice import choose_run
    from pipeline.export.fallback import fallback_clip
    from pipeline.quality.record import SHIPPED_PHYSICS, quality_record, shipped_for

    ran = choose_run(run_dir, name, rows, specs, fps=fps, end=end, cut=cut, judged=judged)
    row, problem, result, chosen = ran.row, ran.problem, ran.result, ran.cut
    clip, clamped, motion = chosen.clip, chosen.clamped, chosen.motion
    if shipped_for(motion.verdict) == SHIPPED_PHYSICS:
        record = quality_record(motion)
    else:  # the physics clip loses: ship the inertialized crossfade of the same length
        fb = fallback_clip(problem, name, fps=fps, n_frames=clip.n_frames, goal_q=clip.qpos[-1])
        clip, clamped, record = fb.clip, fb.clamped, quality_record(motion, blend=fb.blend)
    return _write(run_dir, name, row, problem, clip, clamped, formats, bvh_scale,
                  {"fitness_replayed": _finite(result.fitness), "cut": chosen.describe(),
                   **record}, skeleton)


def _finite(v) -> float | None:
    """A JSON-safe number: None for NaN or inf."""
    return float(v) if math.isfinite(float(v)) else None


def _write(run_dir: Path, name: str, row: dict, problem, clip, clamped: dict, formats,
           bvh_scale: float, extra: dict, skeleton: str = "rig") -> ExportedTransition:
    """Write ``clip``, its stitched preview and the sidecar (plus ``extra``) atomically, on
    the rig or (``skeleton`` "source") on the character's own skeleton."""
    from pipeline.export.preview import preview_clip
    from pipeline.export.sidecar import sidecar
    from pipeline.store import atomic_write_bytes

    preview, segments = preview_clip(problem, clip)
    on_source = None
    if skeleton == "source":  # the character's own skeleton (on_source.py)
        from pipeline.export.on_source import source_encoder

        on_source = source_encoder(problem.spec, clip, preview, segments,
                                   names=(str(row["source"]), str(row["target"])))
    folder = run_dir / "clips" / name
    files: dict[str, Path] = {}
    encoded = {f"{label}.{fmt}": (on_source.encode(label, fmt)
                                  if on_source and fmt in on_source.formats
                                  else _encode(c, fmt, bvh_scale))
               for label, c in (("transition", clip), ("preview", preview)) for fmt in formats}
    for file_name, data in encoded.items():  # every file encoded before any is written
        atomic_write_bytes(folder / file_name, data)
        files[file_name] = folder / file_name
    meta = sidecar(row, problem.spec, clip, files, clamped=clamped, preview=segments,
                   bvh_scale=bvh_scale)
    if on_source:
        meta["skeleton"] = on_source.describe()
    meta.update(extra)
    files["transition.json"] = folder / "transition.json"
    text = json.dumps(meta, indent=2, allow_nan=False) + "\n"
    atomic_write_bytes(files["transition.json"], text.encode())
    return ExportedTransition(name, str(row["run_id"]), folder, files,
                              float(row["best_fitness"]), str(meta["shipped"]),
                              str((meta.get("via") or {}).get("state", "")))


def _encode(clip, fmt: str, bvh_scale: float) -> bytes:
    if fmt == "glb":
        from pipeline.export.glb import glb_bytes

        return glb_bytes(clip)
    from pipeline.export.bvh import bvh_text

    return bvh_text(clip, scale=bvh_scale).encode()
