"""The page's sections as HTML: one card per transition, the sampler comparison, run health."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from reports.curves import value_label
from reports.goalparts import GoalPart, limiting
from reports.health import Health, format_duration
from reports.html import cards, esc, num, slug, table
from pipeline.quality.metrics import METRIC_ROWS, ClipMetrics
from reports.style import sampler_color
from reports.tables import BASELINE, Panel, TableRow
from pipeline.quality.record import SHIPPED_CROSSFADE, shipped_for
from pipeline.quality.verdict import SEVERITY, checks, verdict


@dataclass
class TransitionView:
    """Everything a transition card shows (built by ``reports.page``)."""

    name: str
    row: dict | None
    parts: list[GoalPart] = field(default_factory=list)
    goal_svg: str = ""
    metrics: dict[str, ClipMetrics] = field(default_factory=dict)
    preview: str = ""  # data URI
    preview_format: str = ""
    strips: list[tuple[str, str, str, str]] = field(default_factory=list)  # clip, label, view, uri
    files: list[tuple[str, str]] = field(default_factory=list)  # (label, relative href)
    duration: float = math.nan
    n_frames: int = 0
    t_max: float = math.nan
    error: str = ""
    no_transition: str = ""  # without an ok run: why its runs found no transition ("" = none)
    fall: str = ""  # why the best clip falls (pipeline.motion.falls), "" if it does not
    end: str = ""  # the exported clip's end treatment
    record: dict = field(default_factory=dict)  # the export's quality record (its sidecar)

    @property
    def verdict(self) -> str:
        """Which clip to ship: the export's verdict when it recorded one for this run, else
        computed here (``pipeline.quality.verdict``); "" without either."""
        if self.record.get("verdict"):
            return str(self.record["verdict"])
        p, c = self.metrics.get("physics"), self.metrics.get("crossfade")
        return (verdict(p, c, self.metrics.get("unblended"), n_frames=self.n_frames,
                        fell=bool(self.fall)) if p and c else "")

    @property
    def shipped(self) -> str:
        """``physics`` or ``crossfade``: what the export ships (or would ship); "" unknown."""
        return str(self.record.get("shipped") or (shipped_for(self.verdict)
                                                  if self.row is not None and self.verdict
                                                  else ""))
    thumb: str = ""  # data URI: the graph matrix's small animated thumbnail (reports.matrix)


def _title(v: TransitionView) -> str:
    """``stand → crouch`` for a default-named transition, else its name."""
    r = v.row or {}
    if r.get("source") and v.name == f"{r['source']}-{r['target']}":
        return esc(f"{r['source']} → {r['target']}")
    return esc(v.name)


def overview_table(views: list[TransitionView]) -> str:
    """One row per transition, worst first (crossfade better, mixed, physics better; then by
    foot sliding against the crossfade): the numbers a reviewer scans before opening a card."""
    rows, attrs = [], []
    for v in sorted(views, key=_worst_first):
        link = f'<a href="#t-{slug(v.name)}">{_title(v)}</a>'
        if v.row is None:
            what = (f'no transition: {esc(v.no_transition)}' if v.no_transition else
                    "no ok run")
            if v.shipped == SHIPPED_CROSSFADE:
                what += " · ships the crossfade"
            rows.append([link, f'<span class="notreached">{what}</span>'] + ["–"] * 7)
            attrs.append({"transition": v.name, "verdict": v.verdict, "shipped": v.shipped})
            continue
        worst = limiting(v.parts) if v.parts else None
        p, c = v.metrics.get("physics"), v.metrics.get("crossfade")
        pair = (lambda a, f: f'{num(getattr(p, a), f)} <span class="unit">vs '
                f'{num(getattr(c, a), f)}</span>' if p and c else "–")
        falls = ' <span class="notreached">falls</span>' if v.fall else ""
        ship = _verdict_pill(v.verdict) + (' <span class="unit">ships the crossfade</span>'
                                           if v.shipped == SHIPPED_CROSSFADE else "")
        rows.append([link, ship, num(v.row["best_fitness"], "{:.4f}") + falls,
                     num(v.duration, "{:.2f} s"), esc(worst.label) if worst else "–",
                     pair("foot_sliding", "{:.3f}"), pair("ground_penetration", "{:.3f}"),
                     pair("self_penetration", "{:.3f}"), pair("seam_out", "{:.2f}")])
        attrs.append({"transition": v.name, "verdict": v.verdict, "shipped": v.shipped})
    head = ["transition", "ship", "best f", "length", "limited by", "foot sliding m/s",
            "ground penetration m", "self-penetration m", "jump into target m/s"]
    return (table(head, rows, numeric=(2, 3, 5, 6, 7, 8), row_attrs=attrs,
                  cls="overview-table")
            + '<p class="caption">Worst first. Metrics: the physics clip as exported vs the '
            'crossfade (lower is better). <i>Ship</i>: the shipping verdict (physics better: every target '
            'met; crossfade better: the physics clip falls, or beats the crossfade on none of '
            'sliding, penetration and the jump into the target; mixed otherwise). Where the '
            'physics clip loses, the export ships the inertialized crossfade in its place. '
            'Self-penetration: the deepest overlap of two body parts that are not joined '
            '(measured only; the simulation does not collide them).</p>')


def _worst_first(v: TransitionView) -> tuple:
    p, c = v.metrics.get("physics"), v.metrics.get("crossfade")
    rank = SEVERITY.get(v.verdict, -1)
    slide = (p.foot_sliding / c.foot_sliding if p and c and c.foot_sliding
             and math.isfinite(p.foot_sliding / c.foot_sliding) else 0.0)
    return (rank, -slide)


def _verdict_pill(text: str) -> str:
    cls = {"physics better": "better", "crossfade better": "worse"}.get(text, "")
    return f'<span class="{cls}">{esc(text or "–")}</span>'


def transition_card(v: TransitionView) -> str:
    """The card of one transition: header pills, preview, metrics, goal parts, filmstrips."""
    open_tag = (f'<article class="transition" id="t-{slug(v.name)}" '
                f'data-transition="{esc(v.name)}">')
    if v.row is None and v.no_transition:
        return (f'{open_tag}<div class="thead"><h3>{_title(v)}</h3></div><div class="note '
                f'error" data-kind="no-transition"><b>No transition.</b> Its runs ran to the '
                f'end, but the best is no better than cutting to the target at once: '
                f'{esc(v.no_transition)}. {_no_transition_ships(v)} See <a href="#health">run '
                f'health</a>.</div>{_files_block(v) if v.files else ""}</article>')
    if v.row is None:
        return (f'{open_tag}<div class="thead"><h3>{_title(v)}</h3></div><div class="note '
                'error">No run of this transition finished ok; see <a href="#health">run '
                'health</a>.</div></article>')
    head = _card_head(v)
    if v.error:
        return (f'{open_tag}{head}<div class="note error">The motion could not be rebuilt from '
                f'this run directory: {esc(v.error)}. The goal parts and curves still apply.'
                f'</div>{_goal_block(v)}{_files_block(v)}</article>')
    degenerate = ""
    if v.fall:
        degenerate = (f'<div class="note error" data-kind="fall"><b>The best clip falls:</b> '
                      f'{esc(v.fall)} (a body other than the feet on the ground, or the hips '
                      'below 60% of standing height, before the cut). docs/moving.md says what '
                      'keeps transitions out of moving clips up.</div>')
    if v.n_frames <= 1:
        degenerate += ('<div class="note">The best trajectory cuts at its first frame: standing '
                       'still scored best. A larger budget or tighter pose sigmas usually fix '
                       'this.</div>')
    left = _preview_block(v) + _goal_block(v)
    right = _metrics_block(v) + _files_block(v)
    return (f'{open_tag}{head}{degenerate}<div class="grid2"><div>{left}</div><div>{right}'
            f'</div></div><h4>Filmstrips</h4><div class="strips">{_strips(v)}</div></article>')


def _card_head(v: TransitionView) -> str:
    r = v.row or {}
    where = value_label(r["vary"], r["value"])
    if r["schedule"] != "single":
        where = f'{r["schedule"]} · {where}'
    pills = [f'<span class="pill key">best f = {num(r["best_fitness"], "{:.4f}")}</span>',
             f'<span class="pill">{esc(where)} · {esc(r["sampler"])} #{int(r["repeat"])}</span>']
    if math.isfinite(v.duration):
        pills.append(f'<span class="pill">{v.duration:.2f} s · {v.n_frames} frames</span>')
    return f'<div class="thead"><h3>{_title(v)}</h3>{"".join(pills)}</div>'


def _preview_block(v: TransitionView) -> str:
    return (f'<figure class="preview"><img data-kind="preview" src="{v.preview}" '
            f'alt="animated preview of {esc(v.name)}: physics and crossfade"><figcaption>'
            f'Left: the physics clip, right: the crossfade, in sync ({esc(v.preview_format)}, '
            'looping). Each plays from 0.5 s of the source before the leave time to 0.5 s of '
            'the target after the enter time; the orange part of the bar is the transition.'
            '</figcaption></figure>')


def _strips(v: TransitionView) -> str:
    return "".join(
        f'<div class="strip"><p class="label">{esc(lab)} <em>{esc(det)} view</em></p>'
        f'<img data-kind="filmstrip" data-clip="{esc(clip)}" data-view="{esc(det)}" '
        f'src="{uri}" alt="{esc(lab)} filmstrip, {esc(det)} view"></div>'
        for clip, lab, det, uri in v.strips)


def _metrics_block(v: TransitionView) -> str:
    phys, cross = v.metrics.get("physics"), v.metrics.get("crossfade")
    if phys is None or cross is None:
        return ""
    sim = v.metrics.get("unblended")
    rows, attrs = [], []
    for attr, label, unit, fmt in METRIC_ROWS:
        a, b = getattr(phys, attr), getattr(cross, attr)
        s = getattr(sim, attr) if sim is not None else float("nan")
        ca, cb = _better(a, b)
        rows.append([f'{esc(label)} <span class="unit">{esc(unit)}</span>',
                     f'<span class="muted">{num(s, fmt)}</span>',
                     f'<span class="{ca}">{num(a, fmt)}</span>',
                     f'<span class="{cb}">{num(b, fmt)}</span>'])
        attrs.append({"metric": attr, "physics": repr(float(a)), "crossfade": repr(float(b)),
                      "unblended": repr(float(s))})
    failed = [c for c in checks(phys, cross, sim, n_frames=v.n_frames, fell=bool(v.fall))
              if not c.ok]
    why = ("every shipping target met" if not failed else "missed: " + "; ".join(
        f"{esc(c.name)} {c.value:.3g} &gt; {c.limit:.3g}" for c in failed))
    ships = (' The export ships the <b>inertialized crossfade</b> in its place.'
             if v.shipped == SHIPPED_CROSSFADE else "") + _via_note(v.record.get("via"))
    head = (f'<p class="limit" data-kind="verdict" data-verdict="{esc(v.verdict)}" '
            f'data-shipped="{esc(v.shipped)}">Ship: {_verdict_pill(v.verdict)} '
            f'<span class="unit">({why})</span>.{ships}</p>')
    end = {"planted": "its end inertialized onto the goal pose placed on the simulation's "
                      "planted foot, feet kept by leg IK",
           "inertialize": "its end inertialized onto the goal pose, planted feet kept by leg IK",
           "linear": "its last 0.2 s blended linearly onto the goal pose (the thesis's end)"}
    note = ('<p class="caption">Lower is better; green marks the better of the exported '
            'physics clip and the crossfade. <i>Unblended</i>: the simulated motion alone, before '
            f'the end treatment; <i>exported</i>: the clip as written, '
            f'{end.get(v.end, esc(v.end))}. Foot sliding: horizontal speed of a foot within 2 cm '
            'of the ground (– = no contact). End-pose error: at the last frame (0 by construction '
            'for the exported clip and the crossfade; the unblended motion\'s is how far the '
            'physics got). Velocity jumps: mean bone velocity change at each seam. Jerk at '
            '30 fps.</p>')
    return ("<h4>Best clip vs crossfade</h4>" + head
            + table(["metric", "unblended physics", "exported physics", "crossfade"], rows,
                    numeric=(1, 2, 3), row_attrs=attrs, cls="metrics-table") + note)


def _via_note(via) -> str:
    """One sentence for a clip shipped through a still state (``pipeline.export.via``)."""
    if not isinstance(via, dict) or not via.get("legs"):
        return ""
    legs = " then ".join(esc(str(g.get("transition", ""))) for g in via["legs"])
    return (f' Shipped <b>through {esc(str(via.get("state", "")))}</b>: the exported {legs}, '
            f'joined at that pose (the one-step clip: {esc(str(via.get("direct", "")))}).')


def _no_transition_ships(v: TransitionView) -> str:
    """What the export ships for a transition without one."""
    if v.shipped != SHIPPED_CROSSFADE:
        return "Nothing was exported."
    blend = (v.record.get("metrics") or {}).get("blend") or {}
    jump = blend.get("seam_out")
    return ("The export ships the inertialized crossfade in its place"
            + (f" (jump into the target {jump:.2f} m/s)" if isinstance(jump, float) else "")
            + ".")


def _better(a: float, b: float, tol: float = 1e-9) -> tuple[str, str]:
    if not (math.isfinite(a) and math.isfinite(b)) or abs(a - b) <= tol * max(1.0, abs(a)):
        return "", ""
    return ("better", "worse") if a < b else ("worse", "better")


def _goal_block(v: TransitionView) -> str:
    if not v.parts:
        return ""
    worst = limiting(v.parts)
    line = (f'<p class="limit">Limited most by <b>{esc(worst.label)}</b> '
            f'(factor {worst.factor:.3f}).</p>' if worst else
            '<p class="limit">No goal limits this trajectory.</p>')
    key = worst.key if worst else ""
    return (f'<h4>Goal parts of the best trajectory</h4><div class="goal" data-kind="goal-parts" '
            f'data-limiting="{key}">{line}{v.goal_svg}</div>')


def _files_block(v: TransitionView) -> str:
    if not v.files:
        return ('<h4>Files</h4><p class="caption">Not exported yet: '
                '<code>python -m pipeline export RUN_DIR</code> writes GLB, BVH and a stitched '
                'preview to <code>clips/' + esc(v.name) + '/</code>.</p>')
    links = "".join(f'<a href="{esc(href)}">{esc(label)}</a>' for label, href in v.files)
    return f'<h4>Files</h4><div class="files">{links}</div>'


def sampler_panel(title: str, caption: str, svg: str, panels: list[Panel],
                  tables: list[tuple[list[TableRow], float]]) -> str:
    samplers = [s.sampler for p in panels for s in p.series]
    tested = any(math.isfinite(r.p_thesis) for trows, _ in tables for r in trows)
    rows, classes, attrs = [], [], []
    for panel, (trows, target) in zip(panels, tables):
        best = max((r.final_best for r in trows if math.isfinite(r.final_best)), default=None)
        for k, r in enumerate(trows):
            classes.append("group" if k == 0 else "")
            rows.append(_table_row(panel, r, k == 0, best, target, samplers))
            if tested:  # the thesis pair's test, once per step
                rows[-1].append(num(r.p_thesis, "{:.3g}") if k == 0 else "")
            attrs.append({"step": panel.step, "sampler": r.sampler, "runs": r.runs_ok,
                          "final": repr(r.final_best), "reach": "" if r.reach is None else r.reach,
                          "evals-per-s": repr(r.evals_per_s), "failed": r.failed,
                          "p-thesis": repr(r.p_thesis)})
    head = ["step", "sampler", "runs", "mean final best (IQR)",
            f"samples to reach {BASELINE}'s final best", "evals/s", "failed"]
    if tested:
        head.append("p, sequential vs independent (Mann-Whitney U)")
    body = table(head, rows, numeric=(2, 3, 4, 5, 6, 7)[:len(head) - 1], row_classes=classes,
                 row_attrs=attrs,
                 cls="sampler-table")
    first = panels[0]
    return (f'<div class="panel" id="curves-{slug(first.schedule)}-{slug(first.transition)}" '
            f'data-schedule="{esc(first.schedule)}" data-transition="{esc(first.transition)}">'
            f'<h3>{esc(title)}</h3><p class="caption">{caption}</p>'
            f'<figure data-kind="curves">{svg}</figure>{body}</div>')


def _table_row(panel: Panel, r: TableRow, first: bool, best, target: float,
               samplers: list[str]) -> list[str]:
    step = esc(f"{panel.step}: {value_label(panel.vary, panel.value)}") if first else ""
    final = num(r.final_best, "{:.4f}")
    if best is not None and r.final_best == best and len(samplers) > 1:
        final = f'<span class="better">{final}</span>'
    band = f' <span class="unit">({num(r.final_q25, "{:.3f}")}–{num(r.final_q75, "{:.3f}")})' \
           f'</span>' if r.runs_ok > 1 else ""
    if not math.isfinite(target):
        reach = '<span class="muted">no baseline</span>'
    elif r.reach is None:
        reach = '<span class="notreached">not reached</span>'
    else:
        reach = f"{r.reach:,}"
    sw = f'<span class="swatch" style="background:{sampler_color(r.sampler, samplers)}"></span>'
    failed = f'<span class="notreached">{r.failed}</span>' if r.failed else "0"
    return [step, sw + esc(r.sampler), str(r.runs_ok), final + band, reach,
            num(r.evals_per_s, "{:.1f}"), failed]


def health_section(h: Health, manifest_text: str, renderer: str) -> str:
    """Run health: summary cards, runs by status and reason, failures, workers, versions."""
    items = [(f"{h.runs_ok}/{h.runs_total}", "runs ok", False),
             (str(h.runs_failed), "runs failed", h.runs_failed > 0),
             (f"{h.evaluations:,}", "evaluations", False),
             (f"{sum(h.discarded.values()):,}", "samples discarded", False),
             (format_duration(h.span_s), "wall time (first start → last finish)", False),
             (format_duration(h.run_s), "run time, summed", False),
             (num(h.evals_per_s, "{:.1f}"), "evaluations/s overall", False),
             (f"{len(h.workers)} / {h.cluster_cpus}", "worker processes / cluster CPUs", False),
             (str(h.runs_rerun), "runs re-run (a worker or node was lost)", h.runs_rerun > 0)]
    out = ['<div class="light">' + cards(items) + "</div>", "<h4>Runs by status</h4>",
           table(["status", "reason", "runs"],
                 [[esc(s), esc(r) or '<span class="muted">–</span>', str(n)]
                  for s, r, n in h.by_reason], numeric=(2,), cls="status-table")]
    if h.discarded:
        out += ["<h4>Discarded samples</h4>",
                table(["status", "samples"], [[esc(k), f"{v:,}"] for k, v in
                                              sorted(h.discarded.items())], numeric=(1,))]
    out.append(_failed_runs(h))
    if h.nodes_lost:
        out.append(f'<h4>Cluster</h4><p class="lost-nodes">{len(h.nodes_lost)} node(s) lost '
                   f'while the runs ran: {esc(", ".join(h.nodes_lost))}. Ray ran their runs '
                   f'again on the other nodes ({h.runs_rerun} run(s) re-run); the results do '
                   'not depend on where a run ran.</p>')
    workers = ", ".join(esc(w) for w in h.workers) or "none recorded"
    out += [f'<h4>Workers</h4><p class="muted">{workers}</p>', "<h4>Versions</h4>",
            table(["", "version"], [[esc(k), esc(v)] for k, v in h.versions],
                  cls="versions-table"),
            f'<p class="caption">Pictures: {esc(renderer)}.</p>',
            "<h4>Manifest</h4><details><summary>manifest.resolved.toml</summary>"
            f'<pre id="manifest">{esc(manifest_text) or "not found"}</pre></details>']
    return "".join(out)


def _failed_runs(h: Health, limit: int = 100) -> str:
    if not len(h.failed_runs):
        return ""
    rows = [[esc(x.transition), esc(x.schedule), str(x.step), esc(x.sampler), str(x.repeat),
             f"<code>{esc(x.run_id)}</code>", esc(x.reason)]
            for x in h.failed_runs.head(limit).itertuples()]
    more = (f'<p class="caption">… and {len(h.failed_runs) - limit} more (runs.parquet).</p>'
            if len(h.failed_runs) > limit else "")
    return ("<h4>Failed runs</h4>" + table(["transition", "schedule", "step", "sampler",
                                             "repeat", "run", "reason"], rows,
                                            cls="failed-table") + more)
