"""HTML building blocks: escaping, number formats, tables, the page shell and its stylesheet.

The page is one self-contained document: the stylesheet is inline, images are data URIs or
inline SVG, fonts are the reader's system fonts, and there is no script. The only links that
leave the page are plain ``<a href>`` links to the run directory's own exported files.
"""

from __future__ import annotations

import html
import math
from typing import Iterable, Sequence

CSS = """
:root{--ink:#1f2933;--muted:#616e7c;--line:#e4e7eb;--soft:#f5f7fa;--accent:#c2410c;
--good:#0b7a55;--bad:#b42318;--blue:#0072B2;--orange:#E69F00}
*{box-sizing:border-box}
body{margin:0;color:var(--ink);background:#fff;font:15px/1.5 system-ui,-apple-system,"Segoe UI",
Roboto,"Helvetica Neue",Arial,"DejaVu Sans",sans-serif}
.wrap{max-width:1240px;margin:0 auto;padding:0 28px}
header.top{background:#1f2933;color:#f5f7fa;padding:26px 0 22px}
header.top h1{margin:2px 0 4px;font-size:30px;letter-spacing:-.01em}
header.top .eyebrow{text-transform:uppercase;letter-spacing:.12em;font-size:12px;color:#9aa5b1}
header.top .lede{margin:0 0 16px;color:#cbd2d9;max-width:860px}
.cards{display:flex;flex-wrap:wrap;gap:10px}
.card{background:rgba(255,255,255,.07);border:1px solid rgba(255,255,255,.12);border-radius:10px;
padding:9px 14px;min-width:128px}
.card b{display:block;font-size:21px;font-variant-numeric:tabular-nums;color:#fff}
.card span{font-size:12px;color:#9aa5b1}
.card.bad b{color:#ffb4a8}
.light .card{background:var(--soft);border-color:var(--line)}
.light .card b{color:var(--ink)} .light .card span{color:var(--muted)}
.light .card.bad b{color:var(--bad)}
nav.toc{position:sticky;top:0;z-index:5;background:rgba(255,255,255,.94);
border-bottom:1px solid var(--line);backdrop-filter:blur(4px)}
nav.toc a{display:inline-block;padding:10px 14px 9px;color:var(--muted);text-decoration:none;
font-weight:600;font-size:14px}
nav.toc a:hover{color:var(--ink)}
section.part{padding:26px 0 8px}
h2{font-size:22px;margin:0 0 4px}
h2 + .sub{color:var(--muted);margin:0 0 18px}
h3{font-size:18px;margin:0}
h4{font-size:13px;text-transform:uppercase;letter-spacing:.08em;color:var(--muted);
margin:18px 0 8px}
article.transition,div.panel{border:1px solid var(--line);border-radius:14px;padding:18px 20px;
margin:0 0 22px;box-shadow:0 1px 2px rgba(31,41,51,.04)}
.thead{display:flex;flex-wrap:wrap;align-items:baseline;gap:8px 10px;margin-bottom:12px}
.pill{display:inline-block;background:var(--soft);border:1px solid var(--line);border-radius:99px;
padding:1px 10px;font-size:12.5px;color:var(--muted)}
.pill.key{background:#fff4ed;border-color:#fed7c3;color:var(--accent);font-weight:600}
.grid2{display:grid;grid-template-columns:minmax(0,470px) minmax(0,1fr);gap:22px;
align-items:start}
@media (max-width:900px){.grid2{grid-template-columns:1fr}}
figure{margin:0}
figure img{display:block;max-width:100%;height:auto;border-radius:8px;border:1px solid var(--line)}
figcaption,.caption{font-size:12.5px;color:var(--muted);margin-top:6px}
.strips{display:grid;grid-template-columns:1fr;gap:10px}
.strip .label{font-size:12.5px;font-weight:600;margin:0 0 3px}
.strip .label em{font-style:normal;color:var(--muted);font-weight:400}
.strip img{display:block;max-width:100%;height:auto;border-radius:6px;
border:1px solid var(--line)}
table{border-collapse:collapse;width:100%;font-size:13.5px;font-variant-numeric:tabular-nums}
th,td{padding:6px 9px;border-bottom:1px solid var(--line);text-align:left;vertical-align:top}
th{font-size:12px;text-transform:uppercase;letter-spacing:.05em;color:var(--muted);
font-weight:600;background:var(--soft)}
td.num,th.num{text-align:right}
table.versions-table,table.status-table{width:auto;min-width:420px}
tr.group td{border-top:2px solid var(--line)}
td .unit{color:var(--muted);font-size:12px}
.scroll{overflow-x:auto}
table.variants-table{width:auto}
table.variants-table th{text-transform:none;letter-spacing:0;font-size:13.5px}
table.variants-table td.key{color:var(--accent);font-weight:600}
table.variants-table img{display:block;border-radius:8px;border:1px solid var(--line)}
.better{color:var(--good);font-weight:700}
.worse{color:var(--ink)}
.muted{color:var(--muted)}
.notreached{color:var(--bad)}
.swatch{display:inline-block;width:10px;height:10px;border-radius:3px;margin-right:6px;
vertical-align:0}
svg.plot{width:100%;height:auto;display:block;margin:4px auto 12px}
.goal svg.plot{margin:4px 0}
.limit{margin:4px 0 0;font-size:14px}
.limit b{color:var(--accent)}
.files a{display:inline-block;margin:0 8px 6px 0;padding:4px 11px;border:1px solid var(--line);
border-radius:8px;text-decoration:none;color:var(--blue);font-weight:600;font-size:13.5px}
.note{background:#fffbeb;border:1px solid #fde68a;border-radius:10px;padding:9px 13px;
font-size:13.5px;margin:10px 0}
.note.error{background:#fef3f2;border-color:#fecdca}
details{margin:10px 0}
summary{cursor:pointer;font-weight:600}
pre{background:var(--soft);border:1px solid var(--line);border-radius:8px;padding:12px;
overflow:auto;font-size:12.5px;line-height:1.45;max-height:520px}
footer{color:var(--muted);font-size:12.5px;padding:18px 0 40px;border-top:1px solid var(--line);
margin-top:18px}
"""


def esc(value: object) -> str:
    return html.escape(str(value), quote=True)


def num(x: object, fmt: str = "{:.3g}", missing: str = "–") -> str:
    """A number formatted with ``fmt``; ``missing`` for None/NaN/inf."""
    try:
        v = float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return missing
    return fmt.format(v) if math.isfinite(v) else missing


def slug(text: str) -> str:
    """An id-safe version of a name (letters, digits, '-')."""
    out = "".join(c if c.isalnum() else "-" for c in str(text).lower())
    return "-".join(p for p in out.split("-") if p) or "x"


def table(headers: Sequence[str], rows: Iterable[Sequence[str]], *,
          numeric: Sequence[int] = (), row_classes: Sequence[str] | None = None,
          row_attrs: Sequence[dict[str, object]] | None = None, cls: str = "") -> str:
    """A ``<table>``; cells are HTML already (escape before); ``numeric`` column indices align
    right; ``row_attrs`` adds ``data-<key>`` attributes per row (machine-readable values)."""
    head = "".join(f'<th class="num">{h}</th>' if i in numeric else f"<th>{h}</th>"
                   for i, h in enumerate(headers))
    body = []
    for k, row in enumerate(rows):
        attrs = f' class="{row_classes[k]}"' if row_classes and row_classes[k] else ""
        if row_attrs:
            attrs += "".join(f' data-{key}="{esc(v)}"' for key, v in row_attrs[k].items())
        cells = "".join(f'<td class="num">{c}</td>' if i in numeric else f"<td>{c}</td>"
                        for i, c in enumerate(row))
        body.append(f"<tr{attrs}>{cells}</tr>")
    klass = f' class="{esc(cls)}"' if cls else ""
    return (f"<table{klass}><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody>"
            "</table>")


def cards(items: Sequence[tuple[str, str, bool]]) -> str:
    """Summary cards: (value, label, is_bad)."""
    return '<div class="cards">' + "".join(
        f'<div class="card{" bad" if bad else ""}"><b>{esc(v)}</b><span>{esc(k)}</span></div>'
        for v, k, bad in items) + "</div>"


def page(title: str, header: str, nav: Sequence[tuple[str, str]], body: str, footer: str) -> str:
    """The whole document."""
    links = "".join(f'<a href="#{esc(a)}">{esc(t)}</a>' for a, t in nav)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width,initial-scale=1\">"
            f"<title>{esc(title)}</title><style>{CSS}</style></head><body>"
            f"<header class=\"top\"><div class=\"wrap\">{header}</div></header>"
            f"<nav class=\"toc\"><div class=\"wrap\">{links}</div></nav>"
            f"<main class=\"wrap\">{body}</main>"
            f"<footer><div class=\"wrap\">{footer}</div></footer></body></html>\n")
