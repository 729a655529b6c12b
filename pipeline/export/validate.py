"""Run the Khronos glTF-Validator (npm ``gltf-validator``) on exported files.

The validator is a JavaScript library; ``tools/gltf-validator/validate.mjs`` calls its
``validateBytes`` and prints the reports as JSON. Install it once with
``npm ci --prefix tools/gltf-validator`` (the export tests do when ``npm`` is on PATH).
``check_gltf`` raises a ``ValidationError`` unless every file has 0 errors and 0 warnings.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

from pipeline.errors import ValidationError
from pipeline.paths import tools_dir


def validator_dir() -> Path:
    return tools_dir() / "gltf-validator"


def validator_missing() -> str:
    """Why the validator cannot run here ('' when it can)."""
    if shutil.which("node") is None:
        return "node is not installed"
    if not (validator_dir() / "node_modules" / "gltf-validator").is_dir():
        return f"run `npm ci --prefix {validator_dir()}` to install gltf-validator"
    return ""


def validate_gltf(paths: list[str | Path], *, timeout: float = 120.0) -> list[dict]:
    """The validator's JSON report for each file (``report["issues"]["numErrors"]`` ...)."""
    missing = validator_missing()
    if missing:
        raise ValidationError(f"glTF-Validator unavailable: {missing}")
    cmd = ["node", str(validator_dir() / "validate.mjs"), *[str(Path(p).resolve()) for p in paths]]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        raise ValidationError(f"glTF-Validator timed out after {timeout:g} s") from None
    if done.returncode != 0:
        raise ValidationError(f"glTF-Validator failed: {done.stderr.strip()[-500:]}")
    return json.loads(done.stdout)


def summarize(report: dict) -> str:
    """'<file>: E errors, W warnings[: CODE message (pointer); ...]'."""
    issues = report["issues"]
    bad = [m for m in issues["messages"] if m["severity"] <= 1]
    head = f"{report.get('uri', '?')}: {issues['numErrors']} errors, {issues['numWarnings']} warnings"
    details = "; ".join(f"{m['code']} {m['message']} ({m.get('pointer', '')})" for m in bad[:5])
    return head + (f": {details}" if details else "")


def check_gltf(paths: list[str | Path]) -> list[dict]:
    """Validate ``paths``; raise ValidationError naming every file with an error or warning."""
    reports = validate_gltf(paths)
    failed = [r for r in reports if r["issues"]["numErrors"] or r["issues"]["numWarnings"]]
    if failed:
        raise ValidationError("; ".join(summarize(r) for r in failed))
    return reports
