"""``render_report``: a run directory -> ``report/index.html`` (docs/report.md).

Order of work: read the directory; build the sampler panels and tables; per transition pick
the best run, rebuild its clip and the crossfade and measure both; render every picture in one
batch (MuJoCo offscreen, or skeletons); compose filmstrips and previews; write the page
atomically. Progress goes to ``progress_fn(message, fraction)``; nothing here prints.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Callable

import numpy as np

from reports import curves, graphpages, sections
from reports.camera import VIEWS, frame_view
from reports.data import RunData, load_run_dir
from reports.goalparts import goal_chart, goal_parts
from reports.health import format_duration, health_of
from reports.html import cards, esc, num, page
from reports.images import animation_uri, data_uri, filmstrip, preview_frames
from pipeline.quality.kinematics import ClipKinematics
from reports.matrix import thumbnail
from reports.render import FrameRenderer, Shot
from reports.smoothing import THESIS_WIDTH
from reports.tables import build_panels, panel_table
from reports.transitions import (
    Motion, best_runs, exported_record, no_transition_reason, rebuild_task,
)

ProgressFn = Callable[[str, float], None]
FILMSTRIP_FRAMES = 8
STRIP_SIZE = (150, 190)  # px per filmstrip frame
PREVIEW_SIZE = (220, 260)  # px per preview panel
PREVIEW_STEP = 2  # every 2nd 30 fps frame: a 15 fps animation


def render_report(run_dir: str | Path, *, raw: bool = False, smoothing: int = THESIS_WIDTH,
                  renderer: str = "auto", progress_fn: ProgressFn | None = None) -> Path:
    """Write ``run_dir/report/index.html`` and return its path.

    raw: plot the recorded curves instead of the eq. 10.1 smoothing (width ``smoothing``
    samples). renderer: ``auto`` | ``mujoco`` | ``skeleton`` (see ``reports.render``).
    Raises ``ReportError`` if ``run_dir`` holds no runs.parquet.
    """
    say = progress_fn or (lambda message, fraction: None)
    say("reading the run directory", 0.0)
    data = load_run_dir(run_dir)
    say("fitness curves and tables", 0.1)
    panels = _sampler_panels(data, None if raw else smoothing)
    samplers_html = _bench_figures(data.root) + ("".join(panels.values())
                                                 or '<p class="muted">No curves recorded yet.</p>')
    views, renderer_name, note = _transitions(data, renderer, say)
    variants_html = _variants(data, renderer, say)
    say("writing the page", 0.95)
    paged = graphpages.is_paged(views)
    if paged:  # a whole graph: every card on its own page (reports.graphpages)
        samplers_html = _paged_pages(data, views, panels, renderer_name)
    text = _document(data, samplers_html, views, renderer_name, note,
                     smoothing=None if raw else smoothing, paged=paged,
                     variants_html=variants_html)
    out = Path(run_dir) / "report" / "index.html"
    from pipeline.store import atomic_write_bytes

    atomic_write_bytes(out, text.encode("utf-8"))
    out.chmod(0o644)  # a page to share (temporary files are created 0600)
    say(f"report written: {out}", 1.0)
    return out


def _bench_figures(root: Path) -> str:
    """The PNG figures a benchmark left in ``RUN_DIR/bench/`` (``bench thesis``: the thesis's
    figure of its case), inline, in name order; "" when there are none."""
    import base64

    folder = root / "bench"
    out = []
    for png in sorted(folder.glob("*.png")) if folder.is_dir() else []:
        uri = "data:image/png;base64," + base64.b64encode(png.read_bytes()).decode("ascii")
        out.append(f'<figure data-kind="bench" data-file="{esc(png.name)}"><img src="{uri}" '
                   f'alt="{esc(png.stem)}" style="max-width:100%"><figcaption class="caption">'
                   f"bench/{esc(png.name)}</figcaption></figure>")
    return "".join(out)


def _sampler_sections(data: RunData, smoothing: int | None) -> str:
    """One figure + table per (schedule, transition)."""
    panels = _sampler_panels(data, smoothing)
    return "".join(panels.values()) or '<p class="muted">No curves recorded yet.</p>'


def _sampler_panels(data: RunData, smoothing: int | None) -> dict[str, str]:
    """transition -> its figures + tables, one per schedule (a paged report puts them on the
    transition's own page)."""
    panels = build_panels(data.runs, data.curves)
    groups: dict[tuple[str, str], list] = {}
    for p in panels:
        groups.setdefault((p.schedule, p.transition), []).append(p)
    out: dict[str, str] = {}
    for (schedule, transition), group in groups.items():
        if any(s.curves.size for p in group for s in p.series):
            svg = curves.curves_figure(group, smoothing=smoothing)
        else:
            svg = '<div class="note">No run of this schedule finished ok: nothing to plot.</div>'

        tables = [panel_table(p) for p in group]
        out[transition] = out.get(transition, "") + sections.sampler_panel(
            f"{schedule} · {transition}", _curve_caption(group, smoothing), svg, group, tables)
    return out


def _curve_caption(group: list, smoothing: int | None) -> str:
    """The panel's specifics (the method is explained once, in ``_samplers_intro``)."""
    reps = sorted({len(s.curves) for p in group for s in p.series if s.curves.size})
    n = max((s.curves.shape[1] for p in group for s in p.series if s.curves.size), default=0)
    first = group[0]
    parts = []
    if first.vary:
        values = ", ".join(f"{p.value:g}" for p in group)
        parts.append(f"{esc(curves.SIGMA_LABELS.get(first.vary, first.vary))} over {values}")
    parts.append(f"{'/'.join(map(str, reps)) or 'no'} repeat(s) per sampler, {n:,} samples "
                 "per run")
    parts.append(f"<b>smoothed</b>, a = {smoothing}" if smoothing else "<b>raw</b> curves")
    warn = (" · the kernel is wide for runs this short: <code>--raw</code> or "
            "<code>--smooth A</code> shows more" if smoothing and n < 4 * smoothing else "")
    return " · ".join(parts) + warn


def _samplers_intro(smoothing: int | None) -> str:
    how = (f"<b>smoothed</b> with the thesis's triangular kernel (eq. 10.1, a = {smoothing} "
           "samples, weights normalized to sum 1; near the ends the weights that exist are "
           "renormalized)" if smoothing else "<b>raw</b>, as recorded (no smoothing)")
    return ("Fitness development per schedule step, as in the thesis's figures 10.1-10.7: the "
            "mean over repeats of the best-so-far fitness, shaded: the interquartile band over "
            f"repeats, log scale, {how}; grey: the uniform random samples after each reset. "
            "The tables use the raw curves: <i>samples to reach</i> counts the samples a "
            "sampler's mean curve needed to reach the mean final best of the independent "
            "sampler in the same step.")


def _transitions(data: RunData, mode: str, say: ProgressFn
                 ) -> tuple[list[sections.TransitionView], str, str]:
    """Transition cards' content, the renderer used and its note."""
    from pipeline.parallel import map_ordered

    best = best_runs(data.runs, data.exports, data.root)
    views, motions = [], {}
    rows = {name: row for name, row in best.items() if row is not None}
    done = map_ordered(rebuild_task, [(data.root, row) for row in rows.values()],
                       progress_fn=lambda k, n, task: say(f"rebuilt {task[1]['transition']}",
                                                          0.15 + 0.3 * k / max(n, 1)))
    rebuilt = dict(zip(rows, (result for result, _ in done)))
    for name, row in best.items():
        view = sections.TransitionView(name, row, files=_files(data, name),
                                       record=exported_record(data.root, name, row))
        if row is None:
            view.no_transition = no_transition_reason(data.runs, name)
        else:
            view.parts = goal_parts(row)
            view.goal_svg = goal_chart(view.parts)
            motion, view.error = rebuilt[name]
            if motion is not None:
                motions[name] = motion
        views.append(view)
    say("rendering pictures", 0.5)
    specs, shots, plan = _plan_shots(motions)
    rendered = FrameRenderer(mode).render(specs, shots)
    say("composing images", 0.85)
    for view in views:
        if view.name in motions:
            _fill_pictures(view, motions[view.name], [rendered.frames[i] for i in plan[view.name]])
    return views, _renderer_label(rendered.renderer), rendered.note


def _variants(data: RunData, mode: str, say: ProgressFn) -> str:
    """The variants part (``reports.variants``): "" unless ``export --variants`` ran."""
    from reports import variants

    found = variants.load_variants(data)
    if not found:
        return ""
    say("rendering the variants", 0.9)
    variants.render(found, data.root, mode)
    return variants.section(found)


def _files(data: RunData, name: str) -> list[tuple[str, str]]:
    files = data.exports.get(name, [])
    label = {".glb": "GLB", ".bvh": "BVH", ".json": "JSON metadata", ".gltf": "glTF"}
    out = []
    for f in files:
        ext = Path(f).suffix.lower()
        tag = "stitched preview " + ext[1:].upper() if "preview" in f.lower() else \
            label.get(ext, ext[1:].upper() or f)
        out.append((f"{tag} · {f}", f"../clips/{name}/{f}"))
    return out


def _sequences(m: Motion) -> dict[str, np.ndarray]:
    return {"physics": np.concatenate([m.before, m.physics, m.after]),
            "crossfade": np.concatenate([m.before, m.crossfade, m.after])}


def _plan_shots(motions: dict[str, Motion]) -> tuple[list[str], list[Shot], dict[str, list[int]]]:
    """Shots per transition: 4 filmstrips (physics/crossfade x side/front), 2 preview clips."""
    specs, shots, plan = [], [], {}
    for name, m in motions.items():
        from pipeline.jobs import spec_to_json

        specs.append(spec_to_json(m.spec))
        seqs = _sequences(m)
        pts = np.concatenate([ClipKinematics.of(m.rig, q).body_pos.reshape(-1, 3)
                              for q in seqs.values()])
        idx = np.unique(np.round(np.linspace(0, len(m.physics) - 1, FILMSTRIP_FRAMES)).astype(int))
        idx = np.resize(idx, FILMSTRIP_FRAMES) if len(idx) < FILMSTRIP_FRAMES else idx
        plan[name] = []
        for clip_name in ("physics", "crossfade"):
            frames = getattr(m, clip_name)[np.sort(idx)]
            for view in VIEWS:
                cam = frame_view(view, m.heading, pts, *STRIP_SIZE)
                plan[name].append(len(shots))
                shots.append(Shot(len(specs) - 1, frames, cam, STRIP_SIZE))
        cam = frame_view("side", m.heading, pts, *PREVIEW_SIZE)
        for seq in seqs.values():
            plan[name].append(len(shots))
            shots.append(Shot(len(specs) - 1, seq[::PREVIEW_STEP], cam, PREVIEW_SIZE))
    return specs, shots, plan


def _fill_pictures(view: sections.TransitionView, m: Motion, frames: list[np.ndarray]) -> None:
    view.metrics, view.t_max, view.end, view.fall = m.metrics, m.t_max, m.end, m.fall
    view.duration, view.n_frames = m.duration, len(m.physics)
    idx = np.sort(np.resize(np.unique(np.round(np.linspace(0, len(m.physics) - 1,
                                                           FILMSTRIP_FRAMES)).astype(int)),
                            FILMSTRIP_FRAMES))
    times = idx / m.fps
    labels = [("physics", "Physics (best clip)", "side"), ("crossfade", "Crossfade", "side"),
              ("physics", "Physics (best clip)", "front"), ("crossfade", "Crossfade", "front")]
    for (clip, lab, det), f in zip(labels, [frames[0], frames[2], frames[1], frames[3]]):
        uri, _ = data_uri(filmstrip(f, times))
        view.strips.append((clip, lab, det, uri))
    c = len(m.before)
    span = (c // PREVIEW_STEP, (c + len(m.physics) - 1) // PREVIEW_STEP)
    anim = preview_frames(frames[4], frames[5], ("Physics", "Crossfade"), span)
    view.preview, _, view.preview_format = animation_uri(anim, m.fps / PREVIEW_STEP)
    view.thumb = thumbnail(frames[4], m.fps / PREVIEW_STEP)  # the graph matrix's cell


def _renderer_label(name: str) -> str:
    return {"mujoco/egl": "MuJoCo offscreen renderer (EGL)",
            "mujoco/osmesa": "MuJoCo offscreen renderer (OSMesa software OpenGL)",
            "skeleton": "matplotlib skeleton drawing (no OpenGL available)",
            "none": "none (no motion to draw)"}.get(name, name)


def _header(data: RunData, h, n_transitions: int) -> str:
    ok = data.runs[data.runs["status"] == "ok"]
    best = float(ok["best_fitness"].max()) if len(ok) else float("nan")
    desc = data.manifest_value("description") or "Run directory"
    return ('<div class="eyebrow">Transition report</div>'
            f'<h1>{esc(data.name)}</h1><p class="lede">{esc(desc)}'
            f'<span class="muted"> · {esc(data.root.resolve())}</span></p>'
            + cards([(str(n_transitions), "transitions", False),
                     (f"{h.runs_ok}/{h.runs_total}", "runs ok", h.runs_failed > 0),
                     (f"{h.evaluations:,}", "evaluations", False),
                     (format_duration(h.span_s), "wall time", False),
                     (num(best, "{:.4f}"), "best fitness", False)]))


def _paged_pages(data: RunData, views: list, panels: dict[str, str], renderer: str) -> str:
    """Write every transition's own page; the main page's sampler section (a pointer)."""
    footer = f"transition-pipeline {esc(data.versions.get('package', '?'))} · {esc(renderer)}"
    graphpages.write_transition_pages(
        Path(data.root) / "report", views, {v.name: sections.transition_card(v) for v in views},
        panels, run_name=data.name, footer=footer)
    return ('<p class="muted">With this many transitions the fitness curves and sampler tables '
            'are on each transition\'s own page (the links in the matrix and the table above).'
            '</p>')


def _document(data: RunData, samplers_html: str, views: list, renderer: str, note: str, *,
              smoothing: int | None, paged: bool = False, variants_html: str = "") -> str:
    h = health_of(data)
    render_note = (f'<div class="note">Pictures are a matplotlib skeleton drawing because '
                   f'MuJoCo\'s offscreen renderer was unavailable ({esc(note)}).</div>'
                   if renderer.startswith("matplotlib") and note else "")
    overview = sections.overview_table(views)
    if paged:
        overview, cards_html = graphpages.link_overview(overview, views), ""
    else:
        cards_html = "".join(sections.transition_card(v) for v in views)
    body = (graphpages.matrix_section(views, paged,
                                      states=graphpages.state_order(data.manifest_text))
            + f'<section class="part" id="transitions"><h2>Transitions</h2><p class="sub">The '
            f"best clip of each transition next to the crossfade of the same length a user "
            f"would otherwise ship. Pictures: {esc(renderer)}.</p>{render_note}"
            + overview + cards_html + "</section>"
            + (f'<section class="part" id="variants"><h2>Variants</h2><p class="sub">The best '
               f"clip of every schedule step (<code>export --variants</code>), side by side with "
               f"its metrics: pick one by looking.</p>{variants_html}</section>"
               if variants_html else "")
            + '<section class="part" id="samplers"><h2>Sampler comparison</h2><p class="sub">'
            f"{_samplers_intro(smoothing)}</p>{samplers_html}</section>"
            '<section class="part" id="health"><h2>Run health</h2>'
            f"{sections.health_section(h, data.manifest_text, renderer)}</section>")
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    curves_mode = f"smoothed (a = {smoothing})" if smoothing else "raw"
    footer = (f"Generated {stamp} by transition-pipeline "
              f"{esc(data.versions.get('package', '?'))} from <code>{esc(data.root.name)}"
              f"</code> · curves {curves_mode} · pictures: {esc(renderer)}.")
    nav = ([("graph", "Graph")] if len(views) > 1 else []) + [("transitions", "Transitions")] \
        + ([("variants", "Variants")] if variants_html else []) \
        + [("samplers", "Sampler comparison"), ("health", "Run health")]
    return page(f"{data.name} · transition report", _header(data, h, len(views)), nav, body,
                footer)
