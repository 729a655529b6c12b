"""Build hook: the wheel carries the project's data folders as package data, in ``pipeline/data/``.

The rig (``rigs/``), the built-in clips and example manifests (``manifests/``) and the example
clip files those manifests use (``examples/clips/``, with their credits) stay at the checkout's
top level, where the README's commands name them (``python -m pipeline run
manifests/quickstart.toml``). Building a wheel copies them into ``pipeline/data/`` with the same
layout, so every relative reference between them (``../examples/clips/cmu_walk.bvh``) holds in
an install too; ``pipeline.paths`` reads them there. An editable install (``pip install -e .``)
reads them from the checkout. Everything else is in ``pyproject.toml``.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

DATA_FOLDERS = ("rigs", "manifests", "examples/clips")  # relative to the checkout's root
DATA_PACKAGE_DIR = ("pipeline", "data")  # where they go inside the wheel
SKIP = shutil.ignore_patterns("__pycache__", "*.pyc", "*.py")  # generator scripts stay out


class BuildPyWithData(build_py):
    """``build_py`` that also copies ``DATA_FOLDERS`` into ``pipeline/data/`` of the build."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):  # editable: paths.py reads the checkout
            return
        root = Path(__file__).resolve().parent
        dest = Path(self.build_lib).joinpath(*DATA_PACKAGE_DIR)
        for folder in DATA_FOLDERS:
            shutil.copytree(root / folder, dest / folder, ignore=SKIP, dirs_exist_ok=True)


setup(cmdclass={"build_py": BuildPyWithData})
