"""The graph at a glance: a from x to matrix of the transitions (docs/report.md).

Rows are source states, columns target states, in the manifest's state order. Each cell links
to its transition (its own page in a paged report, its card otherwise) and shows a small
animated thumbnail of the physics clip in context and the best fitness. The cell's colour is the
report's verdict (which clip to ship) when it computes one, else the fitness on a log scale
(1e-6 .. 1), so a reviewer sees at once which parts of the graph need a larger budget.
"""

from __future__ import annotations

import math

import numpy as np

from reports.html import esc, num

THUMB_W = 72  # px: thumbnail width (height keeps the preview's aspect)
THUMB_STEP = 2  # every 2nd preview frame (the preview is 15 fps: thumbnails play at 7.5 fps)
LOG_LO, LOG_HI = -6.0, 0.0  # log10 fitness range of the colour scale
# light to dark blue-green (ColorBrewer GnBu), readable with a dark text on the light end
SCALE = ((247, 252, 240), (204, 235, 197), (123, 204, 196), (43, 140, 190), (8, 64, 129))
VERDICT_COLORS = {"physics better": "#b7e4c7", "mixed": "#fde68a",
                  "crossfade better": "#fecdca"}

MATRIX_CSS = """
table.matrix{width:auto;border-collapse:separate;border-spacing:3px;font-size:12px}
table.matrix th{background:none;text-transform:none;letter-spacing:0;font-size:12px;
padding:2px 4px;vertical-align:bottom;color:var(--ink)}
table.matrix th.to{writing-mode:vertical-rl;transform:rotate(180deg);text-align:left;height:96px}
table.matrix th.from{text-align:right;white-space:nowrap;vertical-align:middle}
table.matrix td{padding:3px;border:1px solid var(--line);border-radius:8px;text-align:center;
vertical-align:top;width:84px}
table.matrix td.self{background:var(--soft);color:var(--muted)}
table.matrix td a{display:block;text-decoration:none;color:inherit}
table.matrix td img{display:block;margin:0 auto 2px;border-radius:5px;border:0;
background:#fff}
table.matrix td span{font-variant-numeric:tabular-nums}
.legend{display:flex;flex-wrap:wrap;gap:4px 14px;font-size:12.5px;color:var(--muted);
margin:8px 0}
.legend i{display:inline-block;width:28px;height:11px;border-radius:3px;margin-right:5px;
vertical-align:-1px;border:1px solid var(--line)}
"""


def fitness_color(f: float) -> str:
    """The cell colour of fitness ``f`` (log scale LOG_LO .. LOG_HI); grey when unknown."""
    if not (isinstance(f, (int, float)) and math.isfinite(f)):
        return "#e4e7eb"
    u = (math.log10(max(f, 10 ** LOG_LO)) - LOG_LO) / (LOG_HI - LOG_LO)
    x = min(max(u, 0.0), 1.0) * (len(SCALE) - 1)
    i = min(int(x), len(SCALE) - 2)
    a, b = np.array(SCALE[i]), np.array(SCALE[i + 1])
    r, g, bl = (a + (b - a) * (x - i)).round().astype(int)
    return f"#{r:02x}{g:02x}{bl:02x}"


def thumbnail(frames: np.ndarray, fps: float) -> str:
    """A looping animated data URI of ``frames`` (N, H, W, 3), THUMB_W px wide."""
    from PIL import Image

    from reports.images import animation_uri

    n, h, w, _ = frames.shape
    size = (THUMB_W, max(int(round(h * THUMB_W / w)), 1))
    images = [Image.fromarray(f).resize(size, Image.Resampling.LANCZOS)
              for f in frames[::THUMB_STEP]]
    return animation_uri(images, fps / THUMB_STEP)[0]


def _ink(color: str) -> str:
    """Dark or white text, whichever reads on ``color`` (#rrggbb)."""
    r, g, b = (int(color[i:i + 2], 16) for i in (1, 3, 5))
    return "#1f2933" if 0.299 * r + 0.587 * g + 0.114 * b > 140 else "#fff"


def _states(views, order: list[str] | None = None) -> list[str]:
    """The states of ``order`` (the manifest's) that occur, then any others in order of first
    appearance as a source or target."""
    seen = {s for v in views for s in ((v.row or {}).get("source"), (v.row or {}).get("target"))}
    out = [s for s in (order or []) if s in seen]
    for v in views:
        r = v.row or {}
        for s in (r.get("source"), r.get("target")):
            if s and s not in out:
                out.append(s)
    return out


def _cell(v, href: str, thumb: str, by_verdict: bool) -> str:
    r = v.row or {}
    f = float(r.get("best_fitness", math.nan)) if r else math.nan
    verdict = getattr(v, "verdict", "") or ""
    color = VERDICT_COLORS.get(verdict, "#e4e7eb") if by_verdict else fitness_color(f)
    tip = f"{r.get('source', '')} → {r.get('target', '')} · f = {num(f, '{:.3g}')}"
    tip += f" · {verdict}" if verdict else ""
    via = ((getattr(v, "record", None) or {}).get("via") or {}).get("state", "")
    tip += f" · via {via}" if via else ""
    img = (f'<img data-kind="thumb" src="{thumb}" width="{THUMB_W}" alt="{esc(v.name)}">'
           if thumb else "")
    label = (num(f, "{:.3g}") if r else "no ok run") + (f" · via {via}" if via else "")
    return (f'<td style="background:{color};color:{_ink(color)}" data-transition="{esc(v.name)}" '
            f'data-fitness="{esc(repr(f))}" data-verdict="{esc(verdict)}" data-via="{esc(via)}">'
            f'<a href="{esc(href)}" title="{esc(tip)}">{img}<span>{esc(label)}</span></a></td>')


def matrix_html(views, hrefs: dict[str, str], thumbs: dict[str, str], *,
                states: list[str] | None = None) -> str:
    """The matrix table and its legend. ``hrefs``/``thumbs``: transition name -> link, URI;
    ``states``: the row/column order (the manifest's state order)."""
    states = _states(views, states)
    cells: dict[tuple[str, str], list] = {}
    for v in views:
        r = v.row or {}
        if r.get("source"):
            cells.setdefault((r["source"], r["target"]), []).append(v)
    by_verdict = any(getattr(v, "verdict", "") for v in views)
    head = "".join(f'<th class="to">{esc(s)}</th>' for s in states)
    rows = []
    for a in states:
        tds = []
        for b in states:
            vs = cells.get((a, b), [])
            if a == b and not vs:
                tds.append('<td class="self">–</td>')
            elif not vs:
                tds.append("<td></td>")
            else:  # several named transitions between two states: the best one's cell
                v = max(vs, key=lambda x: float((x.row or {}).get("best_fitness", -1.0)))
                tds.append(_cell(v, hrefs.get(v.name, "#"), thumbs.get(v.name, ""), by_verdict))
        rows.append(f'<tr><th class="from">{esc(a)}</th>{"".join(tds)}</tr>')
    table = (f'<table class="matrix" data-kind="matrix"><thead><tr><th>from \\ to</th>{head}'
             f'</tr></thead><tbody>{"".join(rows)}</tbody></table>')
    return table + _legend(by_verdict)


def _legend(by_verdict: bool) -> str:
    if by_verdict:
        items = "".join(f'<span><i style="background:{c}"></i>{esc(k)}</span>'
                        for k, c in VERDICT_COLORS.items())
        return f'<div class="legend">Colour: the verdict (which clip to ship). {items}</div>'
    steps = "".join(f'<span><i style="background:{fitness_color(10.0 ** e)}"></i>'
                    f'f = 1e{e:d}</span>' for e in range(int(LOG_LO), int(LOG_HI) + 1, 2))
    return (f'<div class="legend">Colour: best fitness, log scale. {steps}'
            '<span><i style="background:#e4e7eb"></i>no ok run</span></div>')
