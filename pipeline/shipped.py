"""What the driver shipped with a run, so a worker node needs no file a manifest names.

A run's problem reads the rig (``rigs/<name>/``), both clips (built-in or files) and the
obstacle meshes. On a cluster those files exist on the driver's machine only: the driver loads
them once (``pipeline.runner.shipping.collect``) into a ``Shipment`` that travels through Ray's
object store with every task, and the task installs it here before it builds its problem. The
loaders (``pipeline.rig.load_rig``, ``pipeline.clips.load_clip``, the scene's mesh reader) look
here first and read the file system only for what was not shipped, so a node with nothing but
the installed package (no checkout, no clip or mesh files, any working directory) runs the same
problem from the same arrays, bit for bit.

Keys: ``("rig", name)`` -> (bones.toml text, MJCF text); ``("clip", ref, rig, bone_map items)``
-> ``Clip``; ``("mesh", path)`` -> (vertices (V, 3) float, faces (F, 3) int), as read from the
file (before the prop's scale). This module imports nothing of the package (the loaders import it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

_INSTALLED: dict[tuple, Any] = {}
_TOKEN: list[str] = [""]  # the installed shipment's token


@dataclass(frozen=True)
class Shipment:
    """Loaded contents by key (see the module's docstring); ``token`` identifies one driver's
    collection, so a worker installs each shipment once however many tasks bring it."""

    token: str
    items: tuple[tuple[tuple, Any], ...] = ()

    def keys(self) -> list[tuple]:
        return [k for k, _ in self.items]


def install(shipment: Shipment | None) -> None:
    """Make ``shipment``'s contents what the loaders find (replacing an earlier shipment)."""
    if shipment is None or shipment.token == _TOKEN[0]:
        return
    _INSTALLED.clear()
    _INSTALLED.update(shipment.items)
    _TOKEN[0] = shipment.token


def uninstall() -> None:
    """Forget the installed shipment (the loaders read files again)."""
    _INSTALLED.clear()
    _TOKEN[0] = ""


def lookup(*key) -> Any | None:
    """The shipped contents under ``key``, or None when nothing was shipped for it."""
    return _INSTALLED.get(key)


def clip_key(ref: str, rig: str, bone_map: dict[str, str] | None) -> tuple:
    return ("clip", str(ref), rig, tuple(sorted((bone_map or {}).items())))
