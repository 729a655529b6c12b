"""Transition animations by spacetime optimization of a simulated humanoid.

The package turns a manifest of clip states and goal-parameter sweeps into physically simulated
transition clips, fitness curves and reports. See ``README.md`` and ``docs/`` for the tour.
"""

from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("transition-pipeline")
except _metadata.PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.1.0"
