"""A report that scales to whole transition graphs: the matrix on the main page, and beyond
``PAGED_OVER`` transitions every transition card (with its sampler panels) on a page of its own.

A graph of 56 transitions would put 56 animated previews and 224 filmstrips into one document
(tens of MB, slow to open). Paged, ``report/index.html`` keeps the header, the from x to matrix
with small animated thumbnails, the overview table and run health; each
``report/transitions/<slug>.html`` holds one transition's card and its fitness curves, and is
self-contained like the main page (inline style and images, no script). Links: matrix cells and
overview rows to the pages, each page back to the main page and to the exported files.
"""

from __future__ import annotations

from pathlib import Path

from reports.html import esc, page, slug
from reports.matrix import MATRIX_CSS, matrix_html

PAGED_OVER = 8  # transitions: more than this and the cards get their own pages
PAGES_DIR = "transitions"
NO_CURVES = '<p class="muted">No curves recorded.</p>'


def is_paged(views) -> bool:
    return len(views) > PAGED_OVER


def page_href(name: str) -> str:
    """The link from ``report/index.html`` to a transition's own page."""
    return f"{PAGES_DIR}/{slug(name)}.html"


def hrefs(views, paged: bool) -> dict[str, str]:
    return {v.name: page_href(v.name) if paged else f"#t-{slug(v.name)}" for v in views}


def state_order(manifest_text: str) -> list[str]:
    """The states of a resolved manifest, in its order ([] when it cannot be read)."""
    import tomllib

    try:
        return list(tomllib.loads(manifest_text).get("states", {}))
    except (tomllib.TOMLDecodeError, ValueError, AttributeError):
        return []


def matrix_section(views, paged: bool, *, states: list[str] | None = None) -> str:
    """The "Graph" section (empty for a run of fewer than two transitions)."""
    if len(views) < 2:
        return ""
    thumbs = {v.name: getattr(v, "thumb", "") for v in views}
    where = ("each cell opens the transition's own page" if paged else
             "each cell jumps to the transition's card")
    return (f'<style>{MATRIX_CSS}</style><section class="part" id="graph"><h2>Graph</h2>'
            f'<p class="sub">Every transition from a state (row) to a state (column): the '
            f'physics clip in context and its best fitness; {where}.</p>'
            + matrix_html(views, hrefs(views, paged), thumbs, states=states) + "</section>")


def link_overview(overview: str, views) -> str:
    """The overview table with its transition links pointed at the transitions' pages."""
    for v in views:
        overview = overview.replace(f'href="#t-{slug(v.name)}"', f'href="{page_href(v.name)}"')
    return overview


def _relink(card: str) -> str:
    """A card's links as seen from ``report/transitions/``."""
    return (card.replace('href="../clips/', 'href="../../clips/')
            .replace('href="#health"', 'href="../index.html#health"'))


def write_transition_pages(report_dir: Path, views, cards: dict[str, str],
                           panels: dict[str, str], *, run_name: str, footer: str) -> list[Path]:
    """Write ``report_dir/transitions/<slug>.html`` for every view; returns the paths.

    cards: transition -> its card HTML; panels: transition -> its sampler panels' HTML."""
    from pipeline.store import atomic_write_bytes

    out = []
    for k, v in enumerate(views):
        prev_v, next_v = views[k - 1] if k else None, views[k + 1] if k + 1 < len(views) else None
        steps = " · ".join(
            f'<a href="{slug(x.name)}.html" style="color:#cbd2d9">{label} {esc(x.name)}</a>'
            for x, label in ((prev_v, "←"), (next_v, "→")) if x is not None)
        header = (f'<div class="eyebrow"><a href="../index.html" style="color:#9aa5b1">'
                  f'{esc(run_name)} · transition report</a></div><h1>{esc(v.name)}</h1>'
                  f'<p class="lede">{steps}</p>')
        body = (f'<section class="part" id="transition">{_relink(cards[v.name])}</section>'
                f'<section class="part" id="samplers"><h2>Sampler comparison</h2>'
                f'{panels.get(v.name) or NO_CURVES}</section>')
        text = page(f"{v.name} · {run_name}", header,
                    [("transition", "Transition"), ("samplers", "Sampler comparison")],
                    body, footer)
        path = report_dir / PAGES_DIR / f"{slug(v.name)}.html"
        atomic_write_bytes(path, text.encode("utf-8"))
        path.chmod(0o644)
        out.append(path)
    return out
