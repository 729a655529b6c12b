"""Frames -> the page's images: filmstrips and the animated side-by-side preview, as data URIs.

Filmstrip: frames side by side, each stamped with its clip time (s). Preview: one animation in
which the physics clip and the crossfade play in sync, each with the source tail before and the
target head after it, under a timeline bar (grey: source and target clips, orange: the
transition) with a playhead. WebP (lossy, small) when Pillow has it, else PNG stills and GIF.
"""

from __future__ import annotations

import base64
import io

import numpy as np

STAMP_BG, STAMP_FG = (255, 255, 255, 200), (31, 41, 51, 255)
BAR_BG, BAR_CLIP, BAR_HEAD = (214, 219, 225), (194, 65, 12), (31, 41, 51)
HEADER_H, BAR_H = 22, 10


def webp_ok() -> bool:
    from PIL import features

    return bool(features.check("webp"))


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: a fixed bitmap font
        return ImageFont.load_default()


def data_uri(image) -> tuple[str, int]:
    """(data URI, bytes) of a Pillow image: WebP (quality 80) or PNG."""
    buf = io.BytesIO()
    if webp_ok():
        image.save(buf, format="WEBP", quality=80, method=4)
        mime = "image/webp"
    else:
        image.save(buf, format="PNG", optimize=True)
        mime = "image/png"
    raw = buf.getvalue()
    return f"data:{mime};base64,{base64.b64encode(raw).decode()}", len(raw)


def filmstrip(frames: np.ndarray, times: np.ndarray):
    """One Pillow image: the frames (N, H, W, 3) left to right, stamped ``t = 0.40 s``."""
    from PIL import Image, ImageDraw

    n, h, w, _ = frames.shape
    strip = Image.new("RGB", (n * w + (n - 1) * 2, h), (255, 255, 255))
    font = _font(11)
    for i, (frame, t) in enumerate(zip(frames, times)):
        tile = Image.fromarray(frame).convert("RGBA")
        over = Image.new("RGBA", tile.size, (0, 0, 0, 0))
        draw = ImageDraw.Draw(over)
        label = f"{t:.2f} s"
        box = draw.textbbox((6, 4), label, font=font)
        draw.rounded_rectangle((box[0] - 4, box[1] - 2, box[2] + 4, box[3] + 2), 4, fill=STAMP_BG)
        draw.text((6, 4), label, font=font, fill=STAMP_FG)
        strip.paste(Image.alpha_composite(tile, over).convert("RGB"), (i * (w + 2), 0))
    return strip


def preview_frames(left: np.ndarray, right: np.ndarray, labels: tuple[str, str],
                   clip_span: tuple[int, int]) -> list:
    """Animation frames (Pillow images): ``left`` and ``right`` (N, H, W, 3) side by side.

    clip_span: (first, last) frame index of the transition clip within the N frames.
    """
    from PIL import Image, ImageDraw

    n, h, w, _ = left.shape
    font = _font(12)
    out = []
    for i in range(n):
        img = Image.new("RGB", (2 * w + 4, HEADER_H + h + BAR_H + 4), (255, 255, 255))
        draw = ImageDraw.Draw(img)
        for k, (frames, label) in enumerate(((left, labels[0]), (right, labels[1]))):
            x0 = k * (w + 4)
            img.paste(Image.fromarray(frames[i]), (x0, HEADER_H))
            draw.text((x0 + 6, 4), label, font=font, fill=STAMP_FG)
        _timeline(draw, i, n, clip_span, 2 * w + 4, HEADER_H + h + 3)
        out.append(img)
    return out


def _timeline(draw, i: int, n: int, span: tuple[int, int], width: int, y: int) -> None:
    def x(k: float) -> float:
        return 4 + (width - 8) * k / max(n - 1, 1)

    draw.rectangle((x(0), y, x(n - 1), y + BAR_H - 4), fill=BAR_BG)
    draw.rectangle((x(span[0]), y, max(x(span[1]), x(span[0]) + 2), y + BAR_H - 4), fill=BAR_CLIP)
    draw.rectangle((x(i) - 1.5, y - 2, x(i) + 1.5, y + BAR_H - 2), fill=BAR_HEAD)


def animation_uri(frames: list, fps: float) -> tuple[str, int, str]:
    """(data URI, bytes, format) of a looping animation of Pillow images at ``fps``."""
    buf = io.BytesIO()
    ms = int(round(1000 / fps))
    durations = [ms] * len(frames)
    if len(frames) > 1:
        durations[-1] = ms * 8  # rest on the target pose before looping
    if webp_ok():
        frames[0].save(buf, format="WEBP", save_all=True, append_images=frames[1:],
                       duration=durations, loop=0, quality=70, method=4)
        mime, fmt = "image/webp", "WebP"
    else:
        from PIL import Image

        pal = [f.convert("P", palette=Image.Palette.ADAPTIVE, colors=128) for f in frames]
        pal[0].save(buf, format="GIF", save_all=True, append_images=pal[1:],
                    duration=durations, loop=0, optimize=True, disposal=1)
        mime, fmt = "image/gif", "GIF"
    raw = buf.getvalue()
    return f"data:{mime};base64,{base64.b64encode(raw).decode()}", len(raw), fmt
