"""Load exported GLB files with three.js ``GLTFLoader`` in Node, as a web engine would.

``tools/three-check/list-animations.mjs`` parses each file with the loader and prints the
animations it found (name, duration in s, track count, ``AnimationClip.validate()``), the
skinned meshes and the bones. Install it once with ``npm ci --prefix tools/three-check`` (the
export tests do when ``npm`` is on PATH). No DOM is needed: the files carry no textures.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

from pipeline.errors import ValidationError
from pipeline.paths import tools_dir


def three_dir() -> Path:
    return tools_dir() / "three-check"


def three_missing() -> str:
    """Why the loader check cannot run here ('' when it can)."""
    if shutil.which("node") is None:
        return "node is not installed"
    if not (three_dir() / "node_modules" / "three").is_dir():
        return f"run `npm ci --prefix {three_dir()}` to install three"
    return ""


def load_with_three(paths: list[str | Path], *, timeout: float = 120.0) -> list[dict]:
    """One dict per file: ``animations`` [{name, duration, tracks, valid}], ``skinned_meshes``,
    ``bones``; raises ValidationError when the loader is missing or a file fails to load."""
    missing = three_missing()
    if missing:
        raise ValidationError(f"three.js loader check unavailable: {missing}")
    cmd = ["node", str(three_dir() / "list-animations.mjs"),
           *[str(Path(p).resolve()) for p in paths]]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        raise ValidationError(f"three.js loader check timed out after {timeout:g} s") from None
    try:
        reports = json.loads(done.stdout)
    except json.JSONDecodeError:
        raise ValidationError(f"three.js loader check failed: {done.stderr.strip()[-500:]}"
                              ) from None
    failed = [f"{r['file']}: {r['error']}" for r in reports if "error" in r]
    if failed or done.returncode != 0:
        raise ValidationError("GLTFLoader could not load: " + "; ".join(failed or ["?"]))
    return reports
