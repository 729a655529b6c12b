"""End to end: a tiny real run directory (the real pipeline on Ray, in a subprocess) and its
report (``python -m pipeline report`` in a process that must not import Ray), read back as HTML.

Module-scoped fixtures (kept here rather than in a conftest.py, so this folder adds no
top-level ``conftest`` module next to the others): one run of a 2-value sigma.J sweep,
sequential vs independent, 2 repeats, 40 samples per run (8 runs); stand -> crouch in place
with K = 5, whose initial guess beats the hard cut, so every run ends ok
(pipeline.motion.run_status). About 25 s on 2 cores, most of it Ray's start-up.
"""

from __future__ import annotations

import base64
import ctypes.util
import io
import math
import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

TINY_MANIFEST = """
name = "tiny-report"
description = "stand -> crouch, sJ 200 -> 60, sequential vs independent (report tests)"
rig = "humanoid30"
seed = 3

[defaults]
samples = 40
random_samples = 10
batch_size = 20
control_points = 5
sigma = { P = 0.2, R = 0.2, V = 0.4, J = 100.0, D = 1.0 }

[states.stand]
clip = "stand"
at = 1.0

[states.crouch]
clip = "crouch"
at = 0.0

[[transitions]]
from = "stand"
to = "crouch"

[[schedules]]
name = "jerk"
vary = "sigma.J"
values = [200, 60]
samplers = ["sequential", "independent"]
repeats = 2
"""

REPORT_NO_RAY = (
    "import sys\n"
    "from pipeline.cli import main\n"
    "rc = main(['report', sys.argv[1], '--quiet'])\n"
    "assert 'ray' not in sys.modules, 'the report imported ray'\n"
    "sys.exit(rc)\n"
)


REPO = Path(__file__).resolve().parents[2]


def _run(cmd: list[str], cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    # the checkout first on the path: an editable install made before reports/ had an
    # __init__.py would otherwise see it as an empty namespace package
    path = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p)
    env = dict(os.environ, PYTHONPATH=path)
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise AssertionError(f"{' '.join(cmd[:4])} failed ({proc.returncode}):\n"
                             f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    """A real run directory of the tiny manifest (no report yet)."""
    base = tmp_path_factory.mktemp("report-run")
    manifest = base / "tiny.toml"
    manifest.write_text(TINY_MANIFEST)
    out = base / "run"
    _run([sys.executable, "-m", "pipeline", "run", str(manifest), "--out", str(out),
          "--workers", "2", "--no-report", "--no-export"], base, timeout=600)
    assert (out / "runs.parquet").is_file()
    return out


@pytest.fixture(scope="module")
def report(tiny_run) -> tuple[Path, str, str]:
    """(run_dir, html text, command stdout) after ``python -m pipeline report``."""
    proc = _run([sys.executable, "-c", REPORT_NO_RAY, str(tiny_run)], tiny_run, timeout=600)
    page = tiny_run / "report" / "index.html"
    return tiny_run, page.read_text(encoding="utf-8"), proc.stdout


CHROMIUM = Path("/usr/bin/chromium")
METRICS = ("foot_sliding", "ground_penetration", "self_penetration", "end_pose_error", "seam_in",
           "seam_out", "jerk")
VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source",
        "track", "wbr", "path", "rect", "circle", "use", "stop", "line", "polyline", "polygon",
        "ellipse"}


class Page(HTMLParser):
    """Every element as (tag, attrs, ancestors); text per element; tag balance."""

    def __init__(self, text: str):
        super().__init__(convert_charrefs=True)
        self.elements: list[tuple[str, dict, tuple[str, ...]]] = []
        self.stack: list[str] = []
        self.stack_attrs: list[dict] = []
        self.unbalanced: list[str] = []
        self.text: list[tuple[tuple[str, ...], str]] = []
        self.styles: list[str] = []
        self.feed(text)
        self.close()

    def handle_starttag(self, tag, attrs):
        a = {k: (v or "") for k, v in attrs}
        self.elements.append((tag, a, tuple(self.stack)))
        if tag not in VOID:
            self.stack.append(tag)
            self.stack_attrs.append(a)

    def handle_startendtag(self, tag, attrs):
        self.elements.append((tag, {k: (v or "") for k, v in attrs}, tuple(self.stack)))

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.unbalanced.append(tag)
            if tag in self.stack:
                while self.stack and self.stack.pop() != tag:
                    self.stack_attrs.pop()
                self.stack_attrs.pop()
            return
        self.stack.pop()
        self.stack_attrs.pop()

    def handle_data(self, data):
        if self.stack and self.stack[-1] == "style":
            self.styles.append(data)
        self.text.append((tuple(self.stack), data))

    def find(self, tag: str | None = None, **attrs) -> list[dict]:
        return [a for t, a, _ in self.elements if (tag is None or t == tag)
                and all(a.get(k.replace("_", "-")) == v for k, v in attrs.items())]


@pytest.fixture(scope="module")
def page(report) -> Page:
    return Page(report[1])


def test_command_wrote_the_page_without_importing_ray(report):
    run_dir, text, stdout = report
    assert text.startswith("<!DOCTYPE html>")
    assert "report:" in stdout and str(run_dir / "report" / "index.html") in stdout


def test_html_parses_and_references_no_external_resource(page, report):
    assert not page.unbalanced, page.unbalanced[:10]
    assert not page.stack, page.stack
    assert not page.find("script") and not page.find("link") and not page.find("iframe")
    for tag, attrs, _ in page.elements:
        for key in ("src", "srcset", "poster", "data"):
            if key in attrs and not (tag == "object" and key == "data"):
                assert attrs[key].startswith("data:"), (tag, key, attrs[key][:80])
        href = attrs.get("href") or attrs.get("xlink:href")
        if href is not None:
            assert "://" not in href and not href.startswith("//"), href
            assert href.startswith("#") or href.startswith("../clips/"), href
        assert "url(" not in attrs.get("style", "")
    css = "".join(page.styles)
    assert "@import" not in css and "url(" not in css and "@font-face" not in css
    assert not re.search(r"""(?:src|href)\s*=\s*["']https?:""", report[1])


def test_page_is_small(report):
    size = len(report[1].encode())
    assert 20_000 < size < 3_000_000, size


def _decode(uri: str):
    from PIL import Image

    head, data = uri.split(",", 1)
    assert head.startswith("data:image/") and head.endswith(";base64")
    img = Image.open(io.BytesIO(base64.b64decode(data)))
    img.load()
    return img


def test_every_figure_and_table_is_present(page, report):
    run_dir = report[0]
    runs = pq.read_table(run_dir / "runs.parquet").to_pandas()
    # curves: one figure per (schedule, transition), one panel per step
    for (schedule, transition), g in runs.groupby(["schedule", "transition"]):
        panel = page.find("div", id=f"curves-{schedule}-{transition}")
        assert panel, (schedule, transition)
    svgs = [e for e in page.elements if e[0] == "svg" and "figure" in e[2]]
    assert len(svgs) >= 1
    text = "".join(t for _, t in page.text)
    for value in runs["value"].unique():
        assert f"σJ = {value:g}" in text
    assert "eq. 10.1, a = 300" in text and "smoothed" in text
    # sampler table: a row per (step, sampler)
    rows = page.find("tr", data_sampler="sequential") + page.find("tr", data_sampler="independent")
    assert len(rows) == runs.groupby(["step", "sampler"]).ngroups
    # per transition: preview, 4 filmstrips of >= 8 frames, metrics, goal parts, files
    for transition in runs["transition"].unique():
        assert page.find("article", data_transition=transition)
    (preview,) = page.find("img", data_kind="preview")
    anim = _decode(preview["src"])
    assert getattr(anim, "n_frames", 1) > 8
    strips = page.find("img", data_kind="filmstrip")
    assert {(s["data-clip"], s["data-view"]) for s in strips} == {
        (c, v) for c in ("physics", "crossfade") for v in ("side", "front")}
    for s in strips:
        img = _decode(s["src"])
        assert img.width >= 8 * 100 and img.height >= 100
    metric_rows = page.find("tr")
    got = {r["data-metric"] for r in metric_rows if "data-metric" in r}
    assert got == set(METRICS)
    (goal,) = page.find("div", data_kind="goal-parts")
    assert goal["data-limiting"] in "PRVJD"
    assert "Limited most by" in text and ("Files" in text)
    # health
    for cls in ("status-table", "versions-table"):
        assert page.find("table", **{"class": cls})
    assert page.find("pre", id="manifest") and 'name = "tiny-report"' in text
    assert "runs ok" in text and "evaluations" in text and "worker processes" in text
    assert "Pictures:" in text
    assert ("MuJoCo offscreen renderer" in text) or ("skeleton" in text)
    if ctypes.util.find_library("OSMesa") or ctypes.util.find_library("EGL"):
        assert "MuJoCo offscreen renderer" in text  # CI installs both: no silent fallback


def test_metrics_of_the_best_clip_and_crossfade(page):
    rows = {r["data-metric"]: r for r in page.find("tr") if "data-metric" in r}
    phys = {k: float(v["data-physics"]) for k, v in rows.items()}
    cross = {k: float(v["data-crossfade"]) for k, v in rows.items()}
    assert cross["end_pose_error"] == pytest.approx(0.0, abs=1e-6)
    for name in ("ground_penetration", "end_pose_error", "seam_in", "seam_out"):
        assert math.isfinite(phys[name]) and phys[name] >= 0, name
        assert math.isfinite(cross[name]) and cross[name] >= 0, name


def _independent_tables(run_dir: Path) -> dict[tuple[int, str], dict]:
    """The sampler table computed from the Parquet files alone (pyarrow + pandas)."""
    runs = pq.read_table(run_dir / "runs.parquet").to_pandas()
    cur = ds.dataset(run_dir / "curves", format="parquet", partitioning="hive").to_table()
    cur = cur.to_pandas()
    out = {}
    for step, gs in cur.groupby("step"):
        means, finals = {}, {}
        for sampler, g in gs.groupby("sampler"):
            piv = g.pivot(index="index", columns="run_id", values="best_so_far").sort_index()
            means[sampler], finals[sampler] = piv.mean(axis=1).to_numpy(), piv.iloc[-1]
        target = finals["independent"].mean()
        for sampler in means:
            hit = [i for i, v in enumerate(means[sampler]) if v >= target * (1 - 1e-12)]
            r = runs[(runs["step"] == step) & (runs["sampler"] == sampler)]
            out[(int(step), str(sampler))] = {
                "final": float(finals[sampler].mean()), "reach": hit[0] + 1 if hit else None,
                "runs": int(len(finals[sampler])),
                "evals": float(r.loc[r["status"] == "ok", "evals_per_s"].mean()),
                "failed": int((r["status"] == "failed").sum())}
    return out


def test_sampler_table_equals_an_independent_computation(page, report):
    expected = _independent_tables(report[0])
    rows = [r for r in page.find("tr") if "data-sampler" in r]
    assert len(rows) == len(expected)
    for r in rows:
        e = expected[(int(r["data-step"]), r["data-sampler"])]
        assert float(r["data-final"]) == pytest.approx(e["final"], rel=1e-12)
        assert (int(r["data-reach"]) if r["data-reach"] else None) == e["reach"]
        assert int(r["data-runs"]) == e["runs"] and int(r["data-failed"]) == e["failed"]
        assert float(r["data-evals-per-s"]) == pytest.approx(e["evals"], rel=1e-12)
    # and the shown text carries the same numbers
    text = report[1]
    for e in expected.values():
        assert f"{e['final']:.4f}" in text
        assert (f">{e['reach']:,}<" in text) if e["reach"] else ("not reached" in text)


def test_not_a_run_directory_exits_2(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "pipeline", "report", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "not a run directory" in proc.stderr


@pytest.mark.skipif(not CHROMIUM.exists(), reason="/usr/bin/chromium is not installed "
                    "(.ci/run installs it from .ci/apt-packages)")
def test_page_loads_in_headless_chromium(report, tmp_path):
    from PIL import Image

    shot = tmp_path / "page.png"
    page = report[0] / "report" / "index.html"
    cmd = [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu",
           "--disable-dev-shm-usage", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run",
           "--hide-scrollbars", f"--user-data-dir={tmp_path / 'profile'}",
           "--enable-logging=stderr", "--v=0", f"--screenshot={shot}",
           "--window-size=1280,2000", page.as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    console = [ln for ln in proc.stderr.splitlines() if ":CONSOLE" in ln]
    assert not console, console
    assert shot.is_file(), proc.stderr[-2000:]
    img = Image.open(shot).convert("RGB")
    assert img.size == (1280, 2000)
    colors = img.getcolors(maxcolors=1 << 20)
    assert colors is not None and len(colors) > 500  # pictures and plots, not a blank page
    # the dark header band is at the top: the page really rendered
    assert sum(img.getpixel((20, 20))) < 200


def test_a_copied_run_directory_renders_the_same_tables(report, tmp_path):
    """Paths inside a run directory are relative: a copy elsewhere reports the same numbers
    (renders with skeletons to stay fast)."""
    from reports.data import load_run_dir
    from reports.tables import build_panels, panel_table

    copy = tmp_path / "copied"
    shutil.copytree(report[0], copy, ignore=shutil.ignore_patterns("report"))
    a, b = load_run_dir(report[0]), load_run_dir(copy)
    ta = [panel_table(p)[0] for p in build_panels(a.runs, a.curves)]
    tb = [panel_table(p)[0] for p in build_panels(b.runs, b.curves)]
    assert ta == tb


def test_a_run_directory_whose_clips_are_gone_still_reports(report, tmp_path):
    """Moved to a machine without the source clip files: the card says so, the rest stays."""
    import pyarrow as pa

    from reports import render_report

    copy = tmp_path / "moved"
    shutil.copytree(report[0], copy, ignore=shutil.ignore_patterns("report"))
    table = pq.read_table(copy / "runs.parquet")
    specs = [s.replace('"clip":"crouch"', '"clip":"/nonexistent/crouch.toml"')
             for s in table.column("spec_json").to_pylist()]
    i = table.schema.get_field_index("spec_json")
    pq.write_table(table.set_column(i, "spec_json", pa.array(specs, pa.string())),
                   copy / "runs.parquet")
    text = render_report(copy, raw=True, renderer="skeleton").read_text()
    page = Page(text)
    assert not page.unbalanced
    assert "could not be rebuilt" in text and "crouch.toml" in text
    assert page.find("div", data_kind="goal-parts")
    assert page.find("table", **{"class": "sampler-table"})
    assert "<b>raw</b>" in text and not page.find("img", data_kind="filmstrip")
