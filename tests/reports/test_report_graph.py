"""A report that scales to a whole graph (``reports.graphpages``, ``reports.matrix``): a real
6-transition run directory (3 states, all pairs, tiny budgets, run in this process), exported,
then reported with the paging threshold lowered to 4 transitions (the studio graph has 56; the
layout is the same, and 6 keep the rendering short). The main page holds the from x to matrix
with animated thumbnails linking to one page per transition; every page is self-contained and
opens in headless Chromium."""

from __future__ import annotations

import base64
import io
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest

GRAPH = """
name = "graph-report"
seed = 4
[defaults]
samples = 12
random_samples = 4
batch_size = 6
control_points = 5
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
at = 0.5
[states.walk]
clip = "walk"
at = 0.8
[[transitions]]
pairs = "all"
"""
CHROMIUM = Path("/usr/bin/chromium")
N = 6  # transitions (cells of the matrix); those whose runs found no transition (12 samples
# find one for some pairs only) have a cell but no clip, thumbnail or page


class Tags(HTMLParser):
    """(tag, attrs) of every start tag."""

    def __init__(self, text: str):
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict]] = []
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, {k: v or "" for k, v in attrs}))

    def find(self, tag: str, **attrs) -> list[dict]:
        return [a for t, a in self.tags if t == tag and all(
            a.get(k.replace("_", "-")) == v for k, v in attrs.items())]


@pytest.fixture(scope="module")
def graph_report(tmp_path_factory, build_run_dir):
    from pipeline.export import export_run
    from reports import render_report

    root = tmp_path_factory.mktemp("graph-report")
    (root / "g.toml").write_text(GRAPH)
    run_dir = build_run_dir(root / "g.toml", root / "run")
    export_run(run_dir, formats=["glb"])
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("reports.graphpages.PAGED_OVER", 4)
        index = render_report(run_dir)
    return run_dir, index


def _n_ok(run_dir) -> int:
    from pipeline.store import load_runs

    n = int((load_runs(run_dir).status == "ok").sum())
    assert n >= 2, "the fixture must find some transitions"
    return n


def _decode(uri: str):
    from PIL import Image

    head, data = uri.split(",", 1)
    assert head.startswith("data:image/")
    img = Image.open(io.BytesIO(base64.b64decode(data)))
    img.load()
    return img


def test_main_page_has_the_matrix_and_no_cards(graph_report):
    run_dir, index = graph_report
    page = Tags(index.read_text())
    assert len(page.find("table", data_kind="matrix")) == 1
    cells = [a for t, a in page.tags if t == "td" and "data-transition" in a]
    assert len(cells) == _n_ok(run_dir)
    assert not page.find("article"), "cards are on the transitions' own pages"
    heads = [a for t, a in page.tags if t == "th" and a.get("class") == "from"]
    assert len(heads) == 3, "a row per state"
    text = index.read_text()
    assert text.index(">stand</th>") < text.index(">crouch</th>") < text.index(">walk</th>"), \
        "rows and columns in the manifest's state order"
    thumbs = page.find("img", data_kind="thumb")
    assert len(thumbs) == _n_ok(run_dir)
    assert getattr(_decode(thumbs[0]["src"]), "n_frames", 1) > 4, "animated"
    links = {a["href"] for t, a in page.tags if t == "a" and "href" in a}
    pages = {h for h in links if h.startswith("transitions/")}
    assert len(pages) >= _n_ok(run_dir) and all((index.parent / h).is_file() for h in pages)
    for t, a in page.tags:
        assert not a.get("src", "data:").startswith("http"), "self-contained"


def test_every_transition_page_has_its_card_curves_and_working_links(graph_report):
    run_dir, index = graph_report
    from pipeline.store import load_runs

    runs = load_runs(run_dir)
    ok = set(runs.transition[runs.status == "ok"])
    pages = sorted(p for p in (index.parent / "transitions").glob("*.html") if p.stem in ok)
    assert len(pages) == _n_ok(run_dir)
    for path in pages:
        page = Tags(path.read_text())
        (card,) = page.find("article")
        assert page.find("img", data_kind="preview") and page.find("figure", data_kind="curves")
        for t, a in page.tags:
            href = a.get("href", "")
            if href and not href.startswith("#"):
                assert (path.parent / href.split("#")[0]).resolve().exists(), (path.name, href)
    assert any("clips" in a.get("href", "") for t, a in Tags(pages[0].read_text()).tags)


def test_the_report_shows_the_verdicts_the_export_recorded_in_graph_json(graph_report):
    from pipeline.export.library import read_graph

    from pipeline.store import load_runs

    graph = read_graph(graph_report[0])
    runs = load_runs(graph_report[0])
    shipped = set(runs.transition[runs.status.isin(["ok", "no_transition"])])
    assert {t["name"] for t in graph["transitions"]} == shipped
    html = graph_report[1].read_text()
    for t in graph["transitions"]:
        assert t["verdict"] and t["shipped"] in ("physics", "crossfade")
        assert f'data-transition="{t["name"]}" data-verdict="{t["verdict"]}"' in html


def test_fitness_colours_get_darker_with_fitness():
    from reports.matrix import fitness_color

    lum = [sum(int(fitness_color(f)[i:i + 2], 16) for i in (1, 3, 5))
           for f in (1e-7, 1e-4, 1e-2, 0.5)]
    assert lum == sorted(lum, reverse=True)
    assert fitness_color(float("nan")) == "#e4e7eb"


@pytest.mark.skipif(not CHROMIUM.exists(), reason="/usr/bin/chromium is not installed "
                    "(.ci/run installs it from .ci/apt-packages)")
def test_main_and_transition_pages_open_in_headless_chromium(graph_report, tmp_path):
    index = graph_report[1]
    first = sorted((index.parent / "transitions").glob("*.html"))[0]
    for k, path in enumerate((index, first)):
        shot = tmp_path / f"shot-{k}.png"
        cmd = [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu",
               "--disable-dev-shm-usage", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run",
               f"--user-data-dir={tmp_path / f'profile-{k}'}", "--enable-logging=stderr",
               "--v=0", f"--screenshot={shot}", "--window-size=1280,1600", path.as_uri()]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        console = [ln for ln in proc.stderr.splitlines() if ":CONSOLE" in ln]
        assert not console, console
        assert shot.is_file(), proc.stderr[-2000:]
