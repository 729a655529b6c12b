"""Pictures: cameras, the skeleton fallback and the renderer's fallback order."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.clips import load_clip
from pipeline.jobs import spec_to_json
from pipeline.motion import ClipState, TransitionSpec
from reports.camera import Camera, frame_view
from reports.images import animation_uri, filmstrip, preview_frames
from reports.render import FrameRenderer, RenderFailed, Shot

SIZE = (60, 80)


@pytest.fixture(scope="module")
def spec_json() -> str:
    return spec_to_json(TransitionSpec(ClipState("stand", 1.0), ClipState("crouch", 0.0)))


@pytest.fixture(scope="module")
def shot() -> Shot:
    q = np.stack([load_clip("stand").sample(1.0), load_clip("crouch").sample(0.0)])
    cam = frame_view("side", 0.0, np.array([[-0.3, 0.0, 0.0], [0.3, 0.0, 1.8]]), *SIZE)
    return Shot(0, q, cam, SIZE)


def test_cameras_follow_the_heading_and_frame_the_points():
    pts = np.array([[0.0, 0.0, 0.0], [0.4, 0.0, 1.8], [0.0, 0.3, 1.0]])
    side, front = (frame_view(v, np.radians(30), pts, 150, 190) for v in ("side", "front"))
    assert side.azimuth == pytest.approx(120.0) and front.azimuth == pytest.approx(210.0)
    for cam in (side, front):
        px, depth = cam.project(pts, 150, 190)
        assert np.all(depth > 0)
        assert np.all((px[:, 0] > 0) & (px[:, 0] < 150) & (px[:, 1] > 0) & (px[:, 1] < 190))
    # the side view shows the character's forward direction to the right
    cam = Camera((0.0, 0.0, 1.0), 3.0, 90.0, 0.0)
    (a, b), _ = cam.project(np.array([[0.0, 0, 1.0], [0.5, 0, 1.0]]), 100, 100)
    assert b[0] > a[0]


def test_renderer_falls_back_to_skeletons_and_says_why(monkeypatch, spec_json, shot):
    monkeypatch.setenv("MUJOCO_GL", "no-such-backend")
    with pytest.raises(RenderFailed):
        FrameRenderer("mujoco").render([spec_json], [shot])
    out = FrameRenderer("auto").render([spec_json], [shot])
    assert out.renderer == "skeleton" and "no-such-backend" in out.note
    (frames,) = out.frames
    assert frames.shape == (2, SIZE[1], SIZE[0], 3) and frames.dtype == np.uint8
    assert frames.std() > 5 and not np.array_equal(frames[0], frames[1])


def test_filmstrip_and_animation(spec_json, shot):
    (frames,) = FrameRenderer("skeleton").render([spec_json], [shot]).frames
    strip = filmstrip(np.concatenate([frames] * 4), np.arange(8) / 30)
    assert strip.size == (8 * SIZE[0] + 7 * 2, SIZE[1])
    anim = preview_frames(frames, frames[::-1], ("Physics", "Crossfade"), (0, 1))
    uri, size, fmt = animation_uri(anim, 15.0)
    assert uri.startswith("data:image/") and size > 100 and fmt in ("WebP", "GIF")


def test_shots_split_into_runs_of_about_equal_frames_in_order(shot):
    from reports.render import split_shots

    shots = [Shot(0, np.repeat(shot.qpos[:1], n, axis=0), shot.camera, SIZE)
             for n in (8, 8, 30, 30, 8, 8, 30, 30)]
    for n in (1, 2, 3, 8, 20):
        chunks = split_shots(shots, n)
        assert [s for c in chunks for s in c] == shots  # every shot once, in order
        assert 1 <= len(chunks) <= n and all(chunks)
    assert [[len(s.qpos) for s in c] for c in split_shots(shots, 2)] == [[8, 8, 30, 30]] * 2


def test_mujoco_frames_do_not_depend_on_how_the_shots_are_split(spec_json, shot, monkeypatch):
    """The render workers each take a run of shots; one worker renders the same pixels."""
    import reports.render as render

    shots = [shot, Shot(0, shot.qpos[::-1], shot.camera, SIZE), shot]
    try:
        split = FrameRenderer("mujoco").render([spec_json] * 1, shots).frames
    except RenderFailed as exc:
        pytest.skip(f"no OpenGL backend here: {exc}")
    monkeypatch.setattr(render, "default_workers", lambda n: 1)
    alone = FrameRenderer("mujoco").render([spec_json], shots).frames
    assert len(split) == len(alone) == 3
    for a, b in zip(split, alone):
        np.testing.assert_array_equal(a, b)
