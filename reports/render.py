"""Frames for the report's pictures: MuJoCo's offscreen renderer, or a matplotlib skeleton.

``FrameRenderer.render(specs, shots)`` renders every shot of the report in one child process
(``reports.render_worker``) with ``MUJOCO_GL`` set for it, trying the backends in order: the
user's ``MUJOCO_GL`` if set, else ``egl`` then ``osmesa`` (Mesa's software rasterizers work
without a GPU). If none works (no libEGL/libOSMesa, no display, a crash, a timeout) it draws the
shots as skeletons (``reports.skeleton``) and says why; the page prints which renderer made the
pictures. Modes: ``auto`` (the above), ``mujoco`` (no fallback: raise), ``skeleton``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.parallel import default_workers
from reports.camera import Camera

BACKENDS = ("egl", "osmesa")
MODES = ("auto", "mujoco", "skeleton")


class RenderFailed(RuntimeError):
    """No frame could be rendered with MuJoCo (mode ``mujoco``)."""


@dataclass(frozen=True)
class Shot:
    """Frames ``qpos`` (N, 7 + J) of scene ``model`` (index into the specs) seen by ``camera``,
    ``size`` = (width, height) px."""

    model: int
    qpos: np.ndarray
    camera: Camera
    size: tuple[int, int]


@dataclass(frozen=True)
class Rendered:
    """frames[i]: (N, H, W, 3) uint8 of shot i. renderer: ``mujoco/egl``, ``mujoco/osmesa`` or
    ``skeleton``. note: why the fallback was used ("" otherwise)."""

    frames: list[np.ndarray]
    renderer: str
    note: str = ""

    @property
    def is_mujoco(self) -> bool:
        return self.renderer.startswith("mujoco")


class FrameRenderer:
    """Renders shots; remembers the first working backend for later calls."""

    def __init__(self, mode: str = "auto", *, timeout_s: float | None = None):
        if mode not in MODES:
            raise ValueError(f"renderer must be one of {', '.join(MODES)}, got {mode!r}")
        self.mode, self.timeout_s = mode, timeout_s
        user = os.environ.get("MUJOCO_GL", "").strip().lower()
        self._backends = [user] if user else list(BACKENDS)
        self._failures: list[str] = []

    def render(self, specs: list[str], shots: list[Shot]) -> Rendered:
        if not shots:
            return Rendered([], "none")
        if self.mode != "skeleton":
            for backend in list(self._backends):
                try:
                    frames = self._mujoco(backend, specs, shots)
                    self._backends = [backend]
                    return Rendered(frames, f"mujoco/{backend}")
                except RenderFailed as exc:
                    self._failures.append(f"{backend}: {exc}")
                    self._backends.remove(backend)
            if self.mode == "mujoco":
                raise RenderFailed("; ".join(self._failures) or "no backend to try")
        note = "; ".join(self._failures) if self.mode == "auto" else "skeleton requested"
        return Rendered(skeleton_frames(specs, shots), "skeleton", note)

    def _mujoco(self, backend: str, specs: list[str], shots: list[Shot]) -> list[np.ndarray]:
        """Every shot rendered by ``reports.render_worker`` children, the shots split into one
        run of consecutive shots per core (each shot's pixels depend on it alone)."""
        chunks = split_shots(shots, default_workers(len(shots)))
        timeout = self.timeout_s or 60.0 + 1.0 * max(sum(len(s.qpos) for s in c) for c in chunks)
        env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
        root = str(Path(__file__).resolve().parent.parent)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
        with tempfile.TemporaryDirectory(prefix="report-render-") as tmp:
            procs = []
            for k, chunk in enumerate(chunks):
                job, out = Path(tmp) / f"job{k}.npz", Path(tmp) / f"out{k}.npz"
                np.savez(job, **job_arrays(specs, chunk))
                procs.append((subprocess.Popen(
                    [sys.executable, "-m", "reports.render_worker", str(job), str(out)],
                    env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True),
                    out, len(chunk)))
            frames: list[np.ndarray] = []
            try:
                for proc, out, n in procs:
                    try:
                        _, err = proc.communicate(timeout=timeout)
                    except subprocess.TimeoutExpired:
                        raise RenderFailed(f"timed out after {timeout:.0f} s") from None
                    if proc.returncode != 0 or not out.is_file():
                        raise RenderFailed(_last_line(err) or f"exit code {proc.returncode}")
                    with np.load(out, allow_pickle=False) as z:
                        frames += [z[f"shot{i}"] for i in range(n)]
            finally:
                for proc, _, _ in procs:
                    if proc.poll() is None:
                        proc.kill()
                        proc.wait()
            return frames


def split_shots(shots: list[Shot], n: int) -> list[list[Shot]]:
    """``shots`` as at most ``n`` runs of consecutive shots with about equal frame counts."""
    total = sum(len(s.qpos) for s in shots)
    chunks: list[list[Shot]] = [[]]
    done = 0
    for s in shots:
        if chunks[-1] and done >= total * len(chunks) / n and len(chunks) < n:
            chunks.append([])
        chunks[-1].append(s)
        done += len(s.qpos)
    return chunks


def job_arrays(specs: list[str], shots: list[Shot]) -> dict[str, np.ndarray]:
    """The worker's job file contents (see ``reports.render_worker``)."""
    job: dict[str, np.ndarray] = {"specs": np.array(specs), "n_shots": np.array(len(shots))}
    for i, s in enumerate(shots):
        c = s.camera
        job[f"shot{i}_model"] = np.array(s.model)
        job[f"shot{i}_qpos"] = np.asarray(s.qpos, float)
        job[f"shot{i}_cam"] = np.array([*c.lookat, c.distance, c.azimuth, c.elevation])
        job[f"shot{i}_size"] = np.array(s.size)
    return job


def skeleton_frames(specs: list[str], shots: list[Shot]) -> list[np.ndarray]:
    """Every shot drawn as a skeleton (the no-OpenGL fallback)."""
    from pipeline.jobs import spec_from_json
    from pipeline.rig import load_rig
    from pipeline.quality.kinematics import ClipKinematics
    from reports.skeleton import draw_frames

    rigs = [load_rig(spec_from_json(s).rig) for s in specs]
    out = []
    for s in shots:
        rig = rigs[s.model]
        names = list(rig.bone_names)
        kin = ClipKinematics.of(rig, s.qpos)
        out.append(draw_frames(kin, names, names.index(rig.head_bone), s.camera, *s.size))
    return out


def _last_line(text: str) -> str:
    lines = [ln.strip() for ln in (text or "").splitlines() if ln.strip()]
    return lines[-1][:300] if lines else ""
