"""The manifest's scene tables: ``[environment]`` (boxes, meshes, ``allow_start_overlap``) and
a state's own ``boxes`` (``pipeline.motion.props``), read into ``pipeline.motion.spec``'s
``Environment`` and ``Box``; every error names the table's file and key path."""

from __future__ import annotations

from pathlib import Path

from pipeline.manifest.external import resolve_file
from pipeline.manifest.reader import Table, describe, wrap
from pipeline.motion.spec import Box, Environment, MeshProp


def reason(t: Table, key: str) -> str:
    """An override key: true or a reason string -> the reason ("" when absent or false)."""
    value = t.raw(key, "")
    if isinstance(value, bool):
        return "allowed" if value else ""
    if not isinstance(value, str):
        raise t.error(f"expected true or a reason string, got {describe(value)}", key)
    return value


def parse_boxes(t: Table) -> tuple[Box, ...]:
    """``boxes``: an array of tables of pos (3), size (3: half-sizes) and yaw (deg)."""
    boxes = []
    for b in t.tables("boxes"):
        b.finish(("pos", "size", "yaw"))
        boxes.append(wrap(b, lambda: Box(b.numbers("pos", 3), b.numbers("size", 3),
                                          b.number("yaw", 0.0))))
    return tuple(boxes)


def parse_environment(t: Table, base: Path) -> Environment:
    t.finish(("boxes", "meshes", "allow_start_overlap"))
    boxes, meshes = list(parse_boxes(t)), []
    for m in t.tables("meshes"):
        m.finish(("path", "pos", "yaw", "scale"))
        path = resolve_file(m, "path", base, what="mesh file")
        meshes.append(MeshProp(path, m.numbers("pos", 3, (0.0, 0.0, 0.0)), m.number("yaw", 0.0),
                               m.number("scale", 1.0, positive=True)))
    return Environment(tuple(boxes), tuple(meshes))
