"""The end of an exported clip: from a simulated rollout to frames that end on the target.

The simulation stops near, not on, the target's pose; this package makes the clip that ends
exactly on it (``clip.transition_clip``), by one of the end treatments (``docs/export.md``).
It builds on ``pipeline.clips`` and ``pipeline.rig`` only; ``pipeline.export`` and ``reports``
build on it.
"""
