"""GLB (binary glTF 2.0) export of clips on the rig, with a Mecanim-named skinned skeleton.

Layout of a written file (the Khronos glTF-Validator reports 0 errors and 0 warnings):

- one node per rig bone, named by its Unity Mecanim bone (``Hips``, ``Spine``, ``LeftUpperArm``
  ...), rest translation from the parent, no rest rotation: the rest/bind pose is the rig's
  T-pose, Y up, facing +Z, metres (see ``skeleton.py`` for the frame change);
- a skin over those nodes (``inverseBindMatrices`` = the inverse bind-pose transforms) and a
  mesh node (at the scene root, no transform, as glTF requires of skinned meshes) holding the
  rig's capsules and boxes (``mesh.py``), each vertex bound to its bone with weight 1;
- one animation per clip, named by the clip: ``Hips`` translation plus every bone's rotation,
  LINEAR samplers keyed at the clip's frame rate (times k / fps from 0).
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np

import pipeline
from pipeline.clips.clip import Clip
from pipeline.errors import ConfigError
from pipeline.export.mesh import rig_mesh
from pipeline.export.skeleton import export_pose, export_skeleton

FLOAT, UBYTE, USHORT, UINT = 5126, 5121, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
_TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}
_NUMPY = {FLOAT: np.float32, UBYTE: np.uint8, USHORT: np.uint16, UINT: np.uint32}


class _Packer:
    """Accumulates the binary chunk and the bufferView/accessor JSON entries."""

    def __init__(self) -> None:
        self.blob = bytearray()
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def add(self, data: np.ndarray, component: int, *, width: int | None = None,
            target: int | None = None, minmax: bool = False) -> int:
        """Append ``data`` (count, width) as one bufferView + accessor; returns its index."""
        arr = np.ascontiguousarray(data, dtype=_NUMPY[component])
        width = width or (arr.shape[1] if arr.ndim > 1 else 1)
        arr = arr.reshape(-1, width)
        while len(self.blob) % 4:
            self.blob.append(0)
        view = {"buffer": 0, "byteOffset": len(self.blob), "byteLength": arr.nbytes}
        if target is not None:
            view["target"] = target
        self.blob.extend(arr.tobytes())
        self.views.append(view)
        acc = {"bufferView": len(self.views) - 1, "componentType": component,
               "count": int(arr.shape[0]), "type": _TYPES[width]}
        if minmax:
            acc["min"] = [float(v) for v in arr.min(axis=0)]
            acc["max"] = [float(v) for v in arr.max(axis=0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1


def _check_clips(clips: list[Clip]) -> str:
    if not clips:
        raise ConfigError("no clip to export", field="clips")
    rigs = {c.rig for c in clips}
    if len(rigs) != 1:
        raise ConfigError(f"clips on several rigs ({', '.join(sorted(rigs))}) cannot share a "
                          "skeleton", field="clips")
    return rigs.pop()


def _mesh_json(pack: _Packer, rig: str) -> dict:
    mesh = rig_mesh(rig)
    joints = np.zeros((len(mesh.bone), 4), dtype=np.uint8)
    joints[:, 0] = mesh.bone
    weights = np.zeros((len(mesh.bone), 4))
    weights[:, 0] = 1.0
    index_type = USHORT if len(mesh.positions) < 65535 else UINT
    attributes = {
        "POSITION": pack.add(mesh.positions, FLOAT, target=ARRAY_BUFFER, minmax=True),
        "NORMAL": pack.add(mesh.normals, FLOAT, target=ARRAY_BUFFER),
        "COLOR_0": pack.add(mesh.colors, FLOAT, target=ARRAY_BUFFER),
        "JOINTS_0": pack.add(joints, UBYTE, target=ARRAY_BUFFER),
        "WEIGHTS_0": pack.add(weights, FLOAT, target=ARRAY_BUFFER),
    }
    indices = pack.add(mesh.faces.reshape(-1), index_type, width=1, target=ELEMENT_ARRAY_BUFFER)
    return {"name": f"{rig}_body", "primitives": [
        {"attributes": attributes, "indices": indices, "material": 0, "mode": 4}]}


def _animation_json(pack: _Packer, clip: Clip, n_bones: int) -> tuple[dict, float]:
    pose = export_pose(clip)
    times = np.arange(pose.n_frames, dtype=float) / clip.fps
    t_acc = pack.add(times, FLOAT, width=1, minmax=True)
    samplers = [{"input": t_acc, "output": pack.add(pose.root_pos, FLOAT), "interpolation":
                 "LINEAR"}]
    channels = [{"sampler": 0, "target": {"node": 0, "path": "translation"}}]
    for b in range(n_bones):
        q = pose.local_rot[:, b].astype(np.float32)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        samplers.append({"input": t_acc, "output": pack.add(q, FLOAT), "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": b, "path": "rotation"}})
    return {"name": clip.name, "samplers": samplers, "channels": channels}, float(times[-1])


def _nodes_json(skel) -> list[dict]:
    """One node per bone: Mecanim name, rest translation from the parent, children."""
    nodes = []
    for b, name in enumerate(skel.names):
        node: dict = {"name": name, "translation": [float(v) for v in skel.offsets[b]]}
        if skel.children[b]:
            node["children"] = skel.children[b]
        nodes.append(node)
    return nodes


def gltf_document(clips: list[Clip]) -> tuple[dict, bytes]:
    """The glTF JSON and binary chunk for ``clips`` (one animation each, same rig)."""
    rig = _check_clips(clips)
    skel = export_skeleton(rig)
    pack = _Packer()
    nodes = _nodes_json(skel)
    mesh_node = len(nodes)
    nodes.append({"name": f"{rig}_mesh", "mesh": 0, "skin": 0})
    ibm = np.tile(np.eye(4), (len(skel.names), 1, 1))
    ibm[:, :3, 3] = -skel.bind_pos
    ibm_acc = pack.add(ibm.transpose(0, 2, 1).reshape(-1, 16), FLOAT, width=16)
    meshes = [_mesh_json(pack, rig)]
    animations = [_animation_json(pack, c, len(skel.names))[0] for c in clips]
    doc = {
        "asset": {"version": "2.0", "generator": f"transition-pipeline {pipeline.__version__}"},
        "scene": 0,
        "scenes": [{"name": rig, "nodes": [0, mesh_node]}],
        "nodes": nodes,
        "skins": [{"name": rig, "joints": list(range(len(skel.names))),
                   "inverseBindMatrices": ibm_acc, "skeleton": 0}],
        "meshes": meshes,
        "materials": [{"name": f"{rig}_material", "pbrMetallicRoughness": {
            "baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0,
            "roughnessFactor": 0.8}}],
        "animations": animations,
        "accessors": pack.accessors,
        "bufferViews": pack.views,
        "buffers": [{"byteLength": len(pack.blob)}],
    }
    return doc, bytes(pack.blob)


def glb_bytes(clips: Clip | list[Clip]) -> bytes:
    """A GLB file's bytes holding ``clips`` (a clip or a list of clips on one rig)."""
    clips = [clips] if isinstance(clips, Clip) else list(clips)
    return glb_container(*gltf_document(clips))


def glb_container(doc: dict, blob: bytes) -> bytes:
    """The GLB container (header, JSON chunk, BIN chunk) of a glTF document and its buffer."""
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    blob += b"\0" * (-len(blob) % 4)
    total = 12 + 8 + len(text) + 8 + len(blob)
    return b"".join([struct.pack("<4sII", b"glTF", 2, total),
                     struct.pack("<I4s", len(text), b"JSON"), text,
                     struct.pack("<I4s", len(blob), b"BIN\0"), blob])


def write_glb(clips: Clip | list[Clip], path: str | Path) -> Path:
    """Write ``clips`` as a GLB file (not atomically; ``export_run`` writes atomically)."""
    path = Path(path)
    path.write_bytes(glb_bytes(clips))
    return path
