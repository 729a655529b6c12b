"""The structure of a glTF document, checked before anything is read through it.

The reader (``gltf.py``) follows the document's indices (node children, animation samplers and
targets, accessors, buffer views, buffers, skin joints) and reads the nodes' TRS arrays; a
file that breaks any of them is refused here with a ``ClipError`` naming the key path
(``nodes[3].children``, ``animations[0].channels[2].sampler``), instead of failing somewhere
inside numpy. Also refused: a node with two parents or inside a cycle, interpolation modes
glTF does not define, and an animation too long to sample (``check_extent_of``).
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.clips.clip import check_extent
from pipeline.errors import ClipError
from pipeline.limits import MAX_CLIP_NODE_FRAMES, over

INTERPOLATIONS = ("LINEAR", "STEP", "CUBICSPLINE")
_TRS = {"translation": 3, "rotation": 4, "scale": 3, "matrix": 16}


class _Doc:
    def __init__(self, doc: dict, path: str):
        self.doc, self.path = doc, path

    def error(self, message: str, where: str) -> ClipError:
        return ClipError(message, source=self.path, field=where)

    def items(self, key: str) -> list:
        value = self.doc.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error("expected an array of objects", key)
        return value

    def index(self, value, count: int, where: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < count:
            raise self.error(f"index {value!r} out of range (the file has {count})", where)
        return value


def check_document(doc: dict, path: str) -> None:
    """Raise a ClipError at the first broken reference or malformed value of ``doc``."""
    d = _Doc(doc, path)
    if not isinstance(doc.get("asset"), dict):
        raise d.error("expected an object with a version", "asset")
    nodes, accessors = d.items("nodes"), d.items("accessors")
    _check_nodes(d, nodes)
    views, buffers = d.items("bufferViews"), d.items("buffers")
    for i, view in enumerate(views):
        d.index(view.get("buffer"), len(buffers), f"bufferViews[{i}].buffer")
    for i, acc in enumerate(accessors):
        if acc.get("bufferView") is not None:
            d.index(acc["bufferView"], len(views), f"accessors[{i}].bufferView")
    for i, skin in enumerate(d.items("skins")):
        joints = skin.get("joints")
        if not isinstance(joints, list) or not joints:
            raise d.error("expected a non-empty array of node indices", f"skins[{i}].joints")
        for j in joints:
            d.index(j, len(nodes), f"skins[{i}].joints")
        if skin.get("inverseBindMatrices") is not None:
            d.index(skin["inverseBindMatrices"], len(accessors), f"skins[{i}].inverseBindMatrices")
    for i, node in enumerate(nodes):
        if node.get("skin") is not None:
            d.index(node["skin"], len(d.items("skins")), f"nodes[{i}].skin")
    for a, anim in enumerate(d.items("animations")):
        _check_animation(d, anim, a, len(nodes), len(accessors))


def _check_nodes(d: _Doc, nodes: list[dict]) -> None:
    parent: dict[int, int] = {}
    for i, node in enumerate(nodes):
        children = node.get("children", [])
        if not isinstance(children, list):
            raise d.error("expected an array of node indices", f"nodes[{i}].children")
        for c in children:
            d.index(c, len(nodes), f"nodes[{i}].children")
            if c in parent or c == i:
                raise d.error(f"node {c} has two parents (or is its own child)",
                              f"nodes[{i}].children")
            parent[c] = i
        for key, width in _TRS.items():
            if key in node and not _numbers(node[key], width):
                raise d.error(f"expected {width} finite numbers", f"nodes[{i}].{key}")
    for i in range(len(nodes)):  # walk up: a cycle never reaches a root
        seen, j = set(), i
        while j in parent:
            if j in seen:
                raise d.error("the node hierarchy has a cycle", f"nodes[{i}]")
            seen.add(j)
            j = parent[j]


def _check_animation(d: _Doc, anim: dict, a: int, n_nodes: int, n_accessors: int) -> None:
    where = f"animations[{a}]"
    samplers, channels = anim.get("samplers", []), anim.get("channels", [])
    if not isinstance(samplers, list) or not isinstance(channels, list):
        raise d.error("expected arrays of samplers and channels", where)
    for s, sampler in enumerate(samplers):
        if not isinstance(sampler, dict):
            raise d.error("expected an object", f"{where}.samplers[{s}]")
        for key in ("input", "output"):
            d.index(sampler.get(key), n_accessors, f"{where}.samplers[{s}].{key}")
        mode = sampler.get("interpolation", "LINEAR")
        if mode not in INTERPOLATIONS:
            raise d.error(f"unknown interpolation {mode!r}; expected one of "
                          f"{', '.join(INTERPOLATIONS)}", f"{where}.samplers[{s}].interpolation")
    for c, channel in enumerate(channels):
        if not isinstance(channel, dict) or not isinstance(channel.get("target", {}), dict):
            raise d.error("expected an object with a target", f"{where}.channels[{c}]")
        d.index(channel.get("sampler"), len(samplers), f"{where}.channels[{c}].sampler")
        node = channel.get("target", {}).get("node")
        if node is not None:
            d.index(node, n_nodes, f"{where}.channels[{c}].target.node")


def _numbers(value, width: int) -> bool:
    return isinstance(value, list) and len(value) == width and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        for v in value)


def check_extent_of(doc, a: int, duration: float, fps: float) -> None:
    """The animation's length and frames, and frames x nodes (every node's transform is
    sampled at every frame), within ``pipeline.limits`` before anything is sampled."""
    where = f"animations[{a}]"
    if not np.isfinite(duration) or duration < 0:
        raise ClipError(f"key times are not finite or not increasing (span {duration})",
                        source=doc.path, field=where)
    frames = int(np.floor(duration * fps + 1e-3)) + 1
    check_extent(duration, frames, source=doc.path, field=where)
    nodes = max(len(doc.items("nodes")), 1)
    if frames * nodes > MAX_CLIP_NODE_FRAMES:
        raise ClipError(over(frames * nodes, MAX_CLIP_NODE_FRAMES,
                             f"node frames ({frames:,} frames x {nodes:,} nodes)"),
                        source=doc.path, field=where)
