"""Where the project's data folders are (rigs/, manifests/, examples/clips/): an install or a
source checkout.

In a checkout they are at the repository's top level beside ``pipeline/``, where an editable
install (``pip install -e .``) reads them. A wheel (``pip install .``) carries copies in
``pipeline/data/`` with the same layout (``setup.py`` puts them there), so the relative clip
references of the example manifests hold in both. ``TRANSITION_PIPELINE_HOME`` overrides both.
``tools/`` (the Node checkers the tests use) exists only in a checkout.
"""

from __future__ import annotations

import os
from pathlib import Path

HOME_ENV = "TRANSITION_PIPELINE_HOME"
_PACKAGE = Path(__file__).resolve().parent


def packaged_data_dir() -> Path:
    """``pipeline/data/`` of an installed wheel (absent in a checkout)."""
    return _PACKAGE / "data"


def checkout_root() -> Path:
    """The folder holding ``pipeline/``: the repository's root in a checkout."""
    return _PACKAGE.parent


def project_root() -> Path:
    """The folder holding ``rigs/``, ``manifests/`` and ``examples/clips/``."""
    env = os.environ.get(HOME_ENV)
    if env:
        return Path(env)
    packaged = packaged_data_dir()
    if (packaged / "rigs").is_dir():
        return packaged
    return checkout_root()


def rigs_dir() -> Path:
    return project_root() / "rigs"


def manifests_dir() -> Path:
    return project_root() / "manifests"


def builtin_clips_dir() -> Path:
    return manifests_dir() / "clips"


def examples_dir() -> Path:
    """The example clip files the example manifests use (``examples/clips/``)."""
    return project_root() / "examples" / "clips"


def tools_dir() -> Path:
    """The checkout's ``tools/`` (glTF-Validator, three.js checker); absent in an install."""
    return checkout_root() / "tools"
