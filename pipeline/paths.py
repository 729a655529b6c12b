"""Where the project's data folders are (rigs/, manifests/), for a source checkout or an install.

The data folders live at the repository's top level beside ``pipeline/`` (DESIGN §2). An install
from a checkout (``pip install -e .``) finds them there; ``TRANSITION_PIPELINE_HOME`` overrides.
"""

from __future__ import annotations

import os
from pathlib import Path


def project_root() -> Path:
    """The folder holding ``rigs/`` and ``manifests/``."""
    env = os.environ.get("TRANSITION_PIPELINE_HOME")
    if env:
        return Path(env)
    return Path(__file__).resolve().parent.parent


def rigs_dir() -> Path:
    return project_root() / "rigs"


def manifests_dir() -> Path:
    return project_root() / "manifests"


def builtin_clips_dir() -> Path:
    return manifests_dir() / "clips"
