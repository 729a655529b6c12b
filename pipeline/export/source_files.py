"""GLB and BVH files on a character file's own skeleton (``[export] skeleton = "source"``).

- **GLB** (a glTF character): the character's file copied whole (nodes, meshes, skins,
  materials, textures and images, embedded in the one binary buffer), without its own
  animations, plus one animation per clip that keys every joint node's translation, rotation
  and scale (LINEAR, times k / fps), so a viewer shows the studio's character playing it and an
  engine's mixer binds every track to a node of its rig. Joint nodes written as a ``matrix``
  are rewritten as TRS (glTF animates TRS only).
- **BVH** (a BVH character): the file's own hierarchy (joint names, OFFSETs, channel order,
  End Sites) with its frames: position channels from the joints' local translations, rotation
  channels the local rotations in each joint's own channel order, degrees, 6 decimals.
"""

from __future__ import annotations

import base64
import copy
import functools
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

import pipeline
from pipeline.export.file_skeleton import FileSkeleton, LocalPose

FLOAT = 5126


@functools.lru_cache(maxsize=4)
def _character(path: str, mtime_ns: int) -> tuple[str, bytes]:
    """The character's glTF JSON (as text, animations removed) and its single binary buffer."""
    import json

    from pipeline.clips.gltf import read_gltf

    doc = read_gltf(path)
    out = copy.deepcopy(doc.json)
    blob, starts = bytearray(), []
    for data in doc.buffers:  # every buffer into one, 8-byte aligned
        blob.extend(b"\0" * (-len(blob) % 8))
        starts.append(len(blob))
        blob.extend(data)
    for view in out.get("bufferViews", []):
        view["byteOffset"] = view.get("byteOffset", 0) + starts[view.get("buffer", 0)]
        view["buffer"] = 0
    for image in out.get("images", []):
        if "uri" in image:
            data, mime = _image_bytes(Path(path), image.pop("uri"))
            blob.extend(b"\0" * (-len(blob) % 8))
            out.setdefault("bufferViews", []).append(
                {"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
            blob.extend(data)
            image["bufferView"] = len(out["bufferViews"]) - 1
            image.setdefault("mimeType", mime)
    _drop_animations(out)
    out["buffers"] = [{"byteLength": len(blob)}]
    out["asset"] = {**out.get("asset", {}), "version": "2.0",
                    "generator": f"transition-pipeline {pipeline.__version__} (source skeleton)"}
    return json.dumps(out), bytes(blob)


def _image_bytes(path: Path, uri: str) -> tuple[bytes, str]:
    if uri.startswith("data:"):
        head, data = uri.split(",", 1)
        return base64.b64decode(data), head[5:].split(";")[0] or "image/png"
    mime = "image/jpeg" if uri.lower().endswith((".jpg", ".jpeg")) else "image/png"
    return (path.parent / uri).read_bytes(), mime


def _drop_animations(doc: dict) -> None:
    """Remove the animations and the accessors and buffer views only they used (indices of
    the rest renumbered), so the copy has no unused objects."""
    anims = doc.pop("animations", [])
    used_by_anims = {s[k] for a in anims for s in a.get("samplers", [])
                     for k in ("input", "output")}
    keep = [i for i in range(len(doc.get("accessors", [])))
            if i not in used_by_anims or _accessor_used_elsewhere(doc, i)]
    new_acc = {old: new for new, old in enumerate(keep)}
    doc["accessors"] = [doc["accessors"][i] for i in keep]
    _renumber_accessors(doc, new_acc)
    views_used = {a["bufferView"] for a in doc["accessors"] if "bufferView" in a}
    views_used |= {im["bufferView"] for im in doc.get("images", []) if "bufferView" in im}
    for a in doc["accessors"]:
        sparse = a.get("sparse")
        if sparse:
            views_used |= {sparse["indices"]["bufferView"], sparse["values"]["bufferView"]}
    keep_v = [i for i in range(len(doc.get("bufferViews", []))) if i in views_used]
    new_v = {old: new for new, old in enumerate(keep_v)}
    doc["bufferViews"] = [doc["bufferViews"][i] for i in keep_v]
    for a in doc["accessors"]:
        if "bufferView" in a:
            a["bufferView"] = new_v[a["bufferView"]]
        if a.get("sparse"):
            for k in ("indices", "values"):
                a["sparse"][k]["bufferView"] = new_v[a["sparse"][k]["bufferView"]]
    for im in doc.get("images", []):
        if "bufferView" in im:
            im["bufferView"] = new_v[im["bufferView"]]


def _accessor_refs(doc: dict):
    """(container, key) of every accessor reference outside animations."""
    for mesh in doc.get("meshes", []):
        for prim in mesh.get("primitives", []):
            for k in prim.get("attributes", {}):
                yield prim["attributes"], k
            if "indices" in prim:
                yield prim, "indices"
            for target in prim.get("targets", []):
                for k in target:
                    yield target, k
    for skin in doc.get("skins", []):
        if "inverseBindMatrices" in skin:
            yield skin, "inverseBindMatrices"


def _accessor_used_elsewhere(doc: dict, i: int) -> bool:
    return any(c[k] == i for c, k in _accessor_refs(doc))


def _renumber_accessors(doc: dict, new: dict[int, int]) -> None:
    for container, key in list(_accessor_refs(doc)):
        container[key] = new[container[key]]


def _trs_nodes(doc: dict, nodes) -> None:
    """Joint nodes given as a ``matrix`` rewritten as translation/rotation/scale."""
    for n in nodes:
        node = doc["nodes"][n]
        if "matrix" in node:
            m = np.array(node.pop("matrix"), dtype=float).reshape(4, 4).T
            s = np.linalg.norm(m[:3, :3], axis=0)
            node["translation"] = [float(v) for v in m[:3, 3]]
            node["rotation"] = [float(v) for v in Rotation.from_matrix(m[:3, :3] / s).as_quat()]
            node["scale"] = [float(v) for v in s]


def _read(doc: dict, pack, index: int) -> np.ndarray:
    """A float accessor of the document being built, as (count, width) float64."""
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    width = {"VEC3": 3, "VEC4": 4, "MAT4": 16}[acc["type"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    stride = view.get("byteStride") or 4 * width
    raw = np.ndarray((acc["count"], width), np.float32, buffer=bytes(pack.blob), offset=start,
                     strides=(stride, 4))
    return raw.astype(float)


def _root_skinned_meshes(doc: dict, pack) -> None:
    """Skinned mesh nodes moved to the scene root without a transform, as glTF asks (the
    validator warns of others; renderers ignore their transform): their world transform M
    baked into the vertices (positions M v, normals and morph deltas M's rotation) and into
    the inverse bind matrices (IBM M^-1), so every joint's bind pose stays M IBM^-1, the rest
    pose this project's importer reads."""
    from pipeline.clips.gltf import _default_locals, _matrices

    nodes = doc["nodes"]
    parents = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}
    local = _matrices(_default_locals(_Doc(doc))[None])[0]
    for i, node in enumerate(nodes):
        if node.get("skin") is None or node.get("mesh") is None:
            continue
        m, p = local[i], parents.get(i)
        while p is not None:
            m, p = local[p] @ m, parents.get(p)
        if i in parents:
            nodes[parents[i]]["children"].remove(i)
            if not nodes[parents[i]]["children"]:
                del nodes[parents[i]]["children"]
            for scene in doc.get("scenes", []):
                scene["nodes"].append(i)
        for key in ("translation", "rotation", "scale", "matrix"):
            node.pop(key, None)
        if not np.allclose(m, np.eye(4)):
            _bake(doc, pack, node, m)


class _Doc:
    """The node list in the shape ``gltf._default_locals`` reads."""

    def __init__(self, doc: dict):
        self.json = doc

    def items(self, key: str) -> list[dict]:
        return self.json.get(key) or []


def _bake(doc: dict, pack, node: dict, m: np.ndarray) -> None:
    """Node ``node``'s mesh and skin copied with ``m`` baked in (see _root_skinned_meshes)."""
    linear = m[:3, :3]
    rot = linear / np.linalg.norm(linear, axis=0)
    mesh = copy.deepcopy(doc["meshes"][node["mesh"]])
    for prim in mesh["primitives"]:
        attrs = prim["attributes"]
        if "POSITION" in attrs:
            v = _read(doc, pack, attrs["POSITION"]) @ linear.T + m[:3, 3]
            attrs["POSITION"] = pack.add(v, FLOAT, target=34962, minmax=True)
        for key in ("NORMAL", "TANGENT"):
            if key in attrs:
                v = _read(doc, pack, attrs[key])
                v[:, :3] = v[:, :3] @ rot.T
                attrs[key] = pack.add(v, FLOAT, target=34962)
        for target in prim.get("targets", []):
            for key in [k for k in ("POSITION", "NORMAL", "TANGENT") if k in target]:
                v = _read(doc, pack, target[key])[:, :3] @ (linear if key == "POSITION" else rot).T
                target[key] = pack.add(v, FLOAT, minmax=key == "POSITION")
    doc["meshes"].append(mesh)
    node["mesh"] = len(doc["meshes"]) - 1
    skin = copy.deepcopy(doc["skins"][node["skin"]])
    n = len(skin["joints"])
    ibm = (_read(doc, pack, skin["inverseBindMatrices"]).reshape(n, 4, 4).transpose(0, 2, 1)
           if "inverseBindMatrices" in skin else np.tile(np.eye(4), (n, 1, 1)))
    ibm = ibm @ np.linalg.inv(m)
    skin["inverseBindMatrices"] = pack.add(ibm.transpose(0, 2, 1).reshape(n, 16), FLOAT, width=16)
    doc["skins"].append(skin)
    node["skin"] = len(doc["skins"]) - 1


def _continuous(q: np.ndarray) -> np.ndarray:
    """(T, 4) quaternions normalized and kept on one hemisphere frame to frame."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    for f in range(1, len(q)):
        if np.dot(q[f], q[f - 1]) < 0:
            q[f] = -q[f]
    return q


def character_document(skel: FileSkeleton, clips: list[tuple[str, LocalPose]], fps: float
                       ) -> tuple[dict, bytes]:
    """The character's glTF document and buffer with one animation per (name, pose)."""
    import json

    from pipeline.export.glb import _Packer

    text, blob = _character(skel.path, Path(skel.path).stat().st_mtime_ns)
    doc = json.loads(text)
    _trs_nodes(doc, skel.nodes)
    pack = _Packer()
    pack.blob, pack.views, pack.accessors = bytearray(blob), doc.get("bufferViews", []), \
        doc.get("accessors", [])
    _root_skinned_meshes(doc, pack)
    doc["animations"] = [_animation(pack, skel, pose, fps, name) for name, pose in clips]
    doc["bufferViews"], doc["accessors"] = pack.views, pack.accessors
    doc["buffers"] = [{"byteLength": len(pack.blob)}]
    return doc, bytes(pack.blob)


def _animation(pack, skel: FileSkeleton, pose: LocalPose, fps: float, name: str) -> dict:
    T = pose.rot.shape[0]
    t_acc = pack.add(np.arange(T, dtype=float) / fps, FLOAT, width=1, minmax=True)
    samplers, channels = [], []
    for j, node in enumerate(skel.nodes):
        for path, values in (("translation", pose.pos[:, j]),
                             ("rotation", _continuous(pose.rot[:, j].copy())),
                             ("scale", pose.scale[:, j])):
            samplers.append({"input": t_acc, "output": pack.add(values, FLOAT),
                             "interpolation": "LINEAR"})
            channels.append({"sampler": len(samplers) - 1,
                             "target": {"node": int(node), "path": path}})
    return {"name": name, "samplers": samplers, "channels": channels}


def source_glb_bytes(skel: FileSkeleton, clips: list[tuple[str, LocalPose]], fps: float
                     ) -> bytes:
    from pipeline.export.glb import glb_container

    return glb_container(*character_document(skel, clips, fps))


def _fmt(values) -> str:
    return " ".join(f"{x:.6f}" for x in values)


def source_bvh_text(skel: FileSkeleton, pose: LocalPose, fps: float) -> str:
    """The BVH file of ``pose`` on the BVH character's own hierarchy."""
    bvh = skel.source
    kids: list[list[int]] = [[] for _ in bvh.joints]
    for i, j in enumerate(bvh.joints):
        if j.parent >= 0:
            kids[j.parent].append(i)
    lines = ["HIERARCHY"]

    def emit(i: int, depth: int) -> None:
        j, pad = bvh.joints[i], "\t" * depth
        lines.extend([f"{pad}{'ROOT' if j.parent < 0 else 'JOINT'} {j.name}", f"{pad}{{",
                      f"{pad}\tOFFSET {_fmt(j.offset)}"])
        if j.channels:
            lines.append(f"{pad}\tCHANNELS {len(j.channels)} {' '.join(j.channels)}")
        for c in kids[i]:
            emit(c, depth + 1)
        if j.end_site is not None:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{",
                          f"{pad}\t\tOFFSET {_fmt(j.end_site)}", f"{pad}\t}}"])
        lines.append(f"{pad}}}")

    emit(0, 0)
    columns = []
    for i, j in enumerate(bvh.joints):  # joints are in file order = channel order
        if not j.channels:
            continue
        order = j.rotation_order  # fewer than 3 rotation channels: the others' angles dropped
        full = order + "".join(a for a in "XYZ" if a not in order)
        euler = np.unwrap(Rotation.from_quat(pose.rot[:, i]).as_euler(full), axis=0)
        for ch in j.channels:
            if ch.endswith("position"):
                columns.append(pose.pos[:, i, "XYZ".index(ch[0])])
            else:
                columns.append(np.degrees(euler[:, full.index(ch[0])]))
    frames = np.stack(columns, axis=1)
    lines += ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {1.0 / fps:.10g}"]
    lines += [_fmt(row) for row in frames]
    return "\n".join(lines) + "\n"
