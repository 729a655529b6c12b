"""The report's variants: the best clip of every schedule step, side by side (docs/manifest.md,
re-tuning).

``export --variants`` writes ``clips/<transition>/variants/<vary>=<value>.glb`` and a sidecar
per schedule step (``pipeline.export.variants``). For every transition that has them, the page
shows one table whose columns are the variants, so an animator compares them at a glance and
picks one: an animated side view of each clip (the same camera for all), then the best
fitness, the clip's length and cut time, the pose and jerk goal parts, the motion metrics of
``pipeline.quality.metrics`` and links to the files. A sidecar whose run is not in
``runs.parquet`` (an older export, a retired run) is left out. Nothing here prints; ``section`` returns HTML.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from reports.curves import value_label
from reports.html import esc, num, slug

TILE = (200, 240)  # px of one variant's animation (width, height)
STEP = 2  # every 2nd 30 fps frame: a 15 fps animation
ROWS = (  # (label, value of a Variant -> str)
    ("best fitness f", lambda v: num(v.row["best_fitness"], "{:.4f}")),
    ("length", lambda v: num(v.duration, "{:.2f} s")),
    ("pose error μP", lambda v: num(v.row["best_mu_P"], "{:.4f} m²")),
    ("mean sq. jerk μJ", lambda v: num(v.row["best_mu_J"], "{:.4g}")),
    ("foot sliding", lambda v: v.metric("foot_sliding", "{:.3f} m/s")),
    ("ground penetration", lambda v: v.metric("ground_penetration", "{:.3f} m")),
    ("jump into target", lambda v: v.metric("seam_out", "{:.2f} m/s")),
    ("run", lambda v: f'{esc(v.row["sampler"])} #{int(v.row["repeat"])} · '
                      f'<code>{esc(v.row["run_id"])}</code>'),
)


@dataclass
class Variant:
    """One variant column: its name (``sigma.J=65``), the run's row, its files (label, href),
    the rebuilt motion (None when it could not be rebuilt: ``error``), the animation URI."""

    transition: str
    name: str
    row: dict
    files: list[tuple[str, str]] = field(default_factory=list)
    motion: object = None
    error: str = ""
    animation: str = ""

    @property
    def label(self) -> str:
        return value_label(str(self.row["vary"]), float(self.row["value"]))

    @property
    def duration(self) -> float:
        return self.motion.duration if self.motion is not None else math.nan

    def metric(self, name: str, fmt: str) -> str:
        m = self.motion.metrics.get("physics") if self.motion is not None else None
        return num(getattr(m, name), fmt) if m is not None else "–"


def load_variants(data) -> dict[str, list[Variant]]:
    """transition -> its exported variants whose runs are current, in step order."""
    rows = {str(r["run_id"]): r for r in data.runs.to_dict("records")}
    out: dict[str, list[Variant]] = {}
    for transition in dict.fromkeys(data.runs["transition"].astype(str)):
        folder = data.root / "clips" / transition / "variants"
        found = []
        for meta_path in sorted(folder.glob("*.json")) if folder.is_dir() else ():
            meta = _read(meta_path)
            row = rows.get(str(meta.get("run_id")))
            if row is None or row.get("status") != "ok":
                continue
            files = [(f"{Path(f).suffix[1:].upper()} · {f}",
                      f"../clips/{transition}/variants/{f}")
                     for f in sorted(meta.get("files", {}).values())]
            found.append(Variant(transition, meta_path.stem, row, files))
        if found:
            out[transition] = sorted(found, key=lambda v: (v.row["schedule"], v.row["step"]))
    return out


def _read(path: Path) -> dict:
    try:
        meta = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return meta if isinstance(meta, dict) else {}


def render(variants: dict[str, list[Variant]], root: Path, mode: str) -> str:
    """Rebuild every variant's motion from the run directory ``root`` and render the
    animations in one batch; returns the renderer's name ("none": nothing to draw)."""
    from pipeline.jobs import spec_to_json
    from reports.camera import frame_view
    from pipeline.quality.kinematics import ClipKinematics
    from reports.render import FrameRenderer, Shot
    from reports.transitions import build_motion, describe_failure

    specs, shots, owners = [], [], []
    for group in variants.values():
        for v in group:
            try:
                v.motion = build_motion(root, v.row)
            except Exception as exc:  # a missing clip file, ...: the column says so
                v.error = describe_failure(exc)
        built = [v for v in group if v.motion is not None]
        if not built:
            continue
        pts = np.concatenate([ClipKinematics.of(v.motion.rig, _frames(v.motion)).body_pos
                              .reshape(-1, 3) for v in built])
        cam = frame_view("side", built[0].motion.heading, pts, *TILE)
        for v in built:
            specs.append(spec_to_json(v.motion.spec))
            shots.append(Shot(len(specs) - 1, _frames(v.motion)[::STEP], cam, TILE))
            owners.append(v)
    rendered = FrameRenderer(mode).render(specs, shots)
    for v, frames in zip(owners, rendered.frames):
        # the image's own label in ASCII (the bitmap font has no Greek letters)
        v.animation = _animation(frames, v.name.replace("=", " = "), v.motion)
    return rendered.renderer


def _frames(m) -> np.ndarray:
    """The clip with its context: source tail, the physics clip, the target head."""
    return np.concatenate([m.before, m.physics, m.after])


def _animation(frames: np.ndarray, label: str, m) -> str:
    """A looping animation of one variant under a timeline bar (orange: the transition)."""
    from PIL import Image, ImageDraw

    from reports.images import HEADER_H, BAR_H, STAMP_FG, _font, _timeline, animation_uri

    n, h, w, _ = frames.shape
    c = len(m.before)
    span = (c // STEP, (c + len(m.physics) - 1) // STEP)
    font, out = _font(12), []
    for i in range(n):
        img = Image.new("RGB", (w, HEADER_H + h + BAR_H + 4), (255, 255, 255))
        draw = ImageDraw.Draw(img)
        img.paste(Image.fromarray(frames[i]), (0, HEADER_H))
        draw.text((6, 4), label, font=font, fill=STAMP_FG)
        _timeline(draw, i, n, span, w, HEADER_H + h + 3)
        out.append(img)
    return animation_uri(out, m.fps / STEP)[0]


def section(variants: dict[str, list[Variant]]) -> str:
    """The variants part of the page ("" when no transition has exported variants)."""
    if not variants:
        return ""
    return "".join(_table(t, group) for t, group in variants.items())


def _cls(label: str, v: Variant, best: float) -> str:
    """Numbers align right; the best fitness of the row is marked."""
    top = label.startswith("best") and float(v.row["best_fitness"]) == best
    return "num key" if top else "num"


def _table(transition: str, group: list[Variant]) -> str:
    best = max((float(v.row["best_fitness"]) for v in group), default=math.nan)
    head = "".join(f'<th data-variant="{esc(v.name)}">{esc(v.label)}</th>' for v in group)
    pics = "".join(
        f'<td><img data-kind="variant" data-variant="{esc(v.name)}" src="{v.animation}" '
        f'alt="{esc(transition)}, {esc(v.label)}: animated side view"></td>' if v.animation
        else f'<td class="note">{esc(v.error or "not rebuilt")}</td>' for v in group)
    body = [f"<tr><th></th>{pics}</tr>"]
    for label, cell in ROWS:
        cells = "".join(f'<td class="{_cls(label, v, best)}">{cell(v)}</td>' for v in group)
        body.append(f"<tr><th>{esc(label)}</th>{cells}</tr>")
    links = "".join("<td>" + " ".join(f'<a href="{esc(h)}">{esc(t)}</a>' for t, h in v.files)
                    + "</td>" for v in group)
    body.append(f"<tr><th>files</th>{links}</tr>")
    vary = value_label(str(group[0].row["vary"]), float(group[0].row["value"])).split(" =")[0]
    return (f'<article class="transition variants" id="v-{slug(transition)}" '
            f'data-transition="{esc(transition)}"><div class="thead"><h3>{esc(transition)}</h3>'
            f'<span class="pill">{len(group)} variants of {esc(vary)}</span></div>'
            f'<div class="scroll"><table class="variants-table"><thead><tr><th></th>{head}</tr>'
            f'</thead><tbody>{"".join(body)}</tbody></table></div><p class="caption">Each '
            "column: the best clip of one schedule step (over its samplers and repeats), "
            "playing from 0.5 s of the source to 0.5 s of the target, all seen by the same "
            "camera; the orange part of the bar is the transition. Pick one and use its GLB.</p>"
            "</article>")
