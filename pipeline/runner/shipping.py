"""The driver's side of shipping a run's files to the workers (``pipeline.shipped``).

``collect(jobs)`` loads, once, what the jobs' problems read from files: each rig's two texts,
each clip (built-in or file, retargeted onto the rig: the arrays the worker would compute) and
each obstacle mesh's vertices and faces. The driver puts the ``Shipment`` into Ray's object
store once and passes its reference with every task; a node fetches it once. What cannot be
loaded here is left out, so the worker meets the same error as before and records the run as
failed with that reason (a file that broke after validation fails its runs, not the driver).
"""

from __future__ import annotations

import uuid
from typing import Any, Iterable

from pipeline.shipped import Shipment, clip_key


def collect(jobs: Iterable) -> Shipment:
    """The shipment for ``jobs`` (``RunJob``s; jobs whose spec is not a ``TransitionSpec``,
    e.g. a test factory's landscape, need nothing)."""
    from pipeline.motion.spec import TransitionSpec

    items: dict[tuple, Any] = {}
    for spec in {job.spec for job in jobs}:
        if isinstance(spec, TransitionSpec):
            _add_spec(items, spec)
    return Shipment(token=uuid.uuid4().hex, items=tuple(items.items()))


def _add_spec(items: dict[tuple, Any], spec) -> None:
    from pipeline.clips import load_clip
    from pipeline.motion.scene import read_mesh
    from pipeline.rig import rig_texts

    _try(items, ("rig", spec.rig), lambda: rig_texts(spec.rig))
    for state in (spec.source, spec.target):
        bone_map = dict(state.bone_map) if state.bone_map else None
        _try(items, clip_key(state.clip, spec.rig, bone_map),
             lambda: load_clip(state.clip, rig=spec.rig, bone_map=bone_map))
    for i, prop in enumerate(spec.environment.meshes):
        _try(items, ("mesh", prop.path),
             lambda: read_mesh(prop.path, f"environment.meshes[{i}].path"))


def _try(items: dict[tuple, Any], key: tuple, load) -> None:
    if key in items:
        return
    try:
        items[key] = load()
    except Exception:  # the worker meets it again and records the run as failed with it
        pass
