"""glTF 2.0 / GLB import: node TRS animations on a skin, retargeted onto the rig.

``read_gltf`` loads a ``.glb`` or ``.gltf`` file (external ``.bin`` files and data URIs too):
the JSON with the standard library, the buffers with numpy (``pygltflib``'s dataclass decoding
took seconds per file, so it is used only by the tests, as an independent reader). ``gltf_motion`` samples one animation's
translation/rotation/scale channels (LINEAR with slerp for rotations, STEP, CUBICSPLINE) at a
uniform rate (the keys' own rate, e.g. 24 or 30 Hz), evaluates the node hierarchy, and returns
the world transforms of the skin's joints as a ``SourceMotion``. The rest pose is the skin's
bind pose (the inverse bind matrices, placed by the skinned mesh node) when the file has one,
else the nodes' stored TRS. Morph-weight channels are ignored. Units are metres (glTF's).

``load_gltf_clip(path, animation="Walking")`` is what ``load_clip("x.glb#Walking")`` calls.
"""

from __future__ import annotations

import base64
import json
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.clips.clip import Clip, check_file_size
from pipeline.clips.gltf_check import check_document, check_extent_of
from pipeline.clips.retarget import SourceMotion, retarget
from pipeline.errors import ClipError, suggest

_COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
              5126: np.float32}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_PATHS = {"translation": 3, "rotation": 4, "scale": 3}


@dataclass(frozen=True, eq=False)
class GltfDoc:
    """A loaded glTF: its JSON (plain dicts), its buffers' bytes, and node parents (-1: root)."""

    path: str
    json: dict
    buffers: tuple[bytes, ...]
    parents: np.ndarray

    def items(self, key: str) -> list[dict]:
        return self.json.get(key) or []

    @property
    def animation_names(self) -> list[str]:
        return [a.get("name") or f"animation{i}" for i, a in enumerate(self.items("animations"))]

    def node_name(self, i: int) -> str:
        return self.items("nodes")[i].get("name") or f"node{i}"


def read_gltf(path: str | Path) -> GltfDoc:
    """Load a .glb/.gltf file; ClipError if it is neither glTF 2.0 nor readable."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ClipError(f"cannot read the file: {exc.strerror}", source=str(path)) from None
    doc, blob = _split_glb(data, str(path)) if data[:4] == b"glTF" else (_json(data, path), b"")
    check_document(doc, str(path))
    if not str(doc.get("asset", {}).get("version", "")).startswith("2"):
        raise ClipError("not a glTF 2.0 file", source=str(path), field="asset.version")
    nodes = doc.get("nodes") or []
    parents = np.full(len(nodes), -1)
    for i, node in enumerate(nodes):
        for c in node.get("children") or []:
            parents[c] = i
    buffers = tuple(_buffer_bytes(b, i, path, blob) for i, b in enumerate(doc.get("buffers") or []))
    return GltfDoc(str(path), doc, buffers, parents)


def _json(data: bytes, path: Path) -> dict:
    try:
        doc = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError):
        doc = None
    if not isinstance(doc, dict) or "asset" not in doc:
        raise ClipError("neither a GLB (no 'glTF' magic) nor a glTF JSON file", source=str(path),
                        field="file")
    return doc


def _split_glb(data: bytes, path: str) -> tuple[dict, bytes]:
    """The JSON and BIN chunks of a GLB container."""
    if len(data) < 20:
        raise ClipError("truncated GLB header", source=path, field="header")
    _, version, length = struct.unpack_from("<4sII", data, 0)
    if version != 2:
        raise ClipError(f"GLB container version {version}, expected 2", source=path,
                        field="header")
    chunks, pos = {}, 12
    while pos + 8 <= min(length, len(data)):
        size, kind = struct.unpack_from("<I4s", data, pos)
        chunks.setdefault(kind, data[pos + 8:pos + 8 + size])
        pos += 8 + size + (-size % 4)
    if b"JSON" not in chunks:
        raise ClipError("GLB without a JSON chunk", source=path, field="chunks")
    return _json(chunks[b"JSON"], Path(path)), chunks.get(b"BIN\0", b"")


def _looks_like_json_gltf(path: Path) -> bool:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, ValueError, OSError):
        return False
    return isinstance(doc, dict) and "asset" in doc


def clip_file_kind(path: str | Path) -> str:
    """``"gltf"`` (GLB or glTF JSON) or ``"bvh"`` by the file's content, whatever its name;
    ClipError for anything else."""
    path = Path(path)
    try:
        head = path.read_bytes()[:64]
    except OSError as exc:
        raise ClipError(f"cannot read the file: {exc.strerror}", source=str(path)) from None
    if head[:4] == b"glTF" or (head.lstrip()[:1] == b"{" and _looks_like_json_gltf(path)):
        return "gltf"
    if head.lstrip(b"\xef\xbb\xbf \t\r\n")[:9].upper() == b"HIERARCHY":
        return "bvh"
    raise ClipError("neither a BVH file (no HIERARCHY header) nor glTF/GLB (no 'glTF' magic, "
                    "not glTF JSON)", source=str(path), field="file")


def _buffer_bytes(buffer: dict, i: int, path: Path, blob: bytes) -> bytes:
    uri = buffer.get("uri")
    if not uri:
        return blob
    if uri.startswith("data:"):
        return base64.b64decode(uri.split(",", 1)[1])
    try:
        check_file_size(path.parent / uri, field=f"buffers[{i}].uri")
        return (path.parent / uri).read_bytes()
    except OSError as exc:
        raise ClipError(f"buffer {i} file {uri!r}: {exc.strerror}", source=str(path),
                        field=f"buffers[{i}].uri") from None


def read_accessor(doc: GltfDoc, index: int) -> np.ndarray:
    """Accessor ``index`` as float64 (count, width); normalized integers mapped to [-1, 1]."""
    where = f"accessors[{index}]"
    try:
        acc = doc.items("accessors")[index]
        dtype = np.dtype(_COMPONENT[acc["componentType"]]).newbyteorder("<")
        width, count = _WIDTH[acc["type"]], int(acc["count"])
    except (IndexError, KeyError, TypeError):
        raise ClipError("missing or malformed accessor", source=doc.path, field=where) from None
    if "sparse" in acc:
        raise ClipError("sparse accessors are not supported", source=doc.path, field=where)
    if acc.get("bufferView") is None:
        return np.zeros((count, width))
    view = doc.items("bufferViews")[acc["bufferView"]]
    data = doc.buffers[view["buffer"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    stride = view.get("byteStride") or dtype.itemsize * width
    try:
        raw = np.ndarray((count, width), dtype=dtype, buffer=data, offset=start,
                         strides=(stride, dtype.itemsize))
    except (TypeError, ValueError):
        raise ClipError("accessor reaches past the end of its buffer", source=doc.path,
                        field=where) from None
    out = raw.astype(float)
    if acc.get("normalized") and dtype.kind in "iu":
        info = np.iinfo(dtype)
        out = np.maximum(out / info.max, -1.0)
    return out


def _default_locals(doc: GltfDoc) -> np.ndarray:
    """(N, 10) default local TRS: translation (3), rotation (4, x y z w), scale (3)."""
    nodes = doc.items("nodes")
    out = np.zeros((len(nodes), 10))
    for i, n in enumerate(nodes):
        if "matrix" in n:
            m = np.array(n["matrix"], dtype=float).reshape(4, 4).T
            s = np.linalg.norm(m[:3, :3], axis=0)
            out[i] = [*m[:3, 3], *Rotation.from_matrix(m[:3, :3] / s).as_quat(), *s]
        else:
            out[i] = [*n.get("translation", [0, 0, 0]), *n.get("rotation", [0, 0, 0, 1]),
                      *n.get("scale", [1, 1, 1])]
    return out


def _matrices(trs: np.ndarray) -> np.ndarray:
    """(..., 10) TRS -> (..., 4, 4) matrices T R S."""
    shape = trs.shape[:-1]
    flat = trs.reshape(-1, 10)
    m = np.zeros((len(flat), 4, 4))
    m[:, :3, :3] = Rotation.from_quat(flat[:, 3:7]).as_matrix() * flat[:, None, 7:10]
    m[:, :3, 3] = flat[:, :3]
    m[:, 3, 3] = 1.0
    return m.reshape(*shape, 4, 4)


def _globals(doc: GltfDoc, local: np.ndarray) -> np.ndarray:
    """(F, N, 4, 4) world matrices from local ones, parents before children."""
    out = np.empty_like(local)
    done = np.zeros(len(doc.parents), dtype=bool)

    def visit(i: int) -> None:
        p = doc.parents[i]
        if p >= 0 and not done[p]:
            visit(p)
        out[:, i] = local[:, i] if p < 0 else out[:, p] @ local[:, i]
        done[i] = True

    for i in range(len(doc.parents)):
        if not done[i]:
            visit(i)
    return out


def _slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Row-wise shortest-arc slerp of unit quaternions (F, 4) by u (F,)."""
    dot = np.sum(q0 * q1, axis=1)
    q1 = np.where(dot[:, None] < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    s = np.sin(theta)
    small = s < 1e-6
    w0 = np.where(small, 1 - u, np.sin((1 - u) * theta) / np.where(small, 1, s))
    w1 = np.where(small, u, np.sin(u * theta) / np.where(small, 1, s))
    q = w0[:, None] * q0 + w1[:, None] * q1
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def sample_channel(times: np.ndarray, values: np.ndarray, mode: str, path: str, t: np.ndarray
                   ) -> np.ndarray:
    """A sampler's value (F, width) at times ``t`` (s), glTF interpolation ``mode``."""
    if mode == "CUBICSPLINE":
        values = values.reshape(len(times), 3, -1)
    if len(times) == 1:
        v = values[:, 1] if mode == "CUBICSPLINE" else values
        return np.repeat(v[:1], len(t), axis=0)
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    dt = times[k + 1] - times[k]
    u = np.clip((t - times[k]) / np.where(dt > 0, dt, 1), 0.0, 1.0)
    if mode == "STEP":
        return np.where((u >= 1.0)[:, None], values[k + 1], values[k])
    if mode == "CUBICSPLINE":
        u2, u3 = u * u, u * u * u
        out = ((2 * u3 - 3 * u2 + 1)[:, None] * values[k, 1]
               + ((u3 - 2 * u2 + u) * dt)[:, None] * values[k, 2]
               + (-2 * u3 + 3 * u2)[:, None] * values[k + 1, 1]
               + ((u3 - u2) * dt)[:, None] * values[k + 1, 0])
        if path == "rotation":
            out /= np.linalg.norm(out, axis=1, keepdims=True)
        return out
    if path == "rotation":
        return _slerp(values[k], values[k + 1], u)
    return values[k] + u[:, None] * (values[k + 1] - values[k])


def pick_animation(doc: GltfDoc, name: str | None) -> int:
    """Index of the animation ``name`` (None: the first). Clear errors for none/unknown."""
    names = doc.animation_names
    if not names:
        raise ClipError("the file has no animations", source=doc.path, field="animations")
    if name is None:
        return 0
    if name not in names:
        raise ClipError(f"no animation {name!r}{suggest(name, names)}; the file's animations: "
                        f"{', '.join(names)}", source=doc.path, field=f"animation {name!r}")
    return names.index(name)


def _channels(doc: GltfDoc, a: int) -> list[tuple[int, str, np.ndarray, np.ndarray, str]]:
    """(node, path, times, values, interpolation) of animation ``a``'s TRS channels."""
    anim = doc.items("animations")[a]
    out = []
    for c in anim.get("channels") or []:
        target = c.get("target", {})
        path, node = target.get("path"), target.get("node")
        if path not in _PATHS or node is None:
            continue  # morph weights, or an extension's target
        s = anim["samplers"][c["sampler"]]
        times = read_accessor(doc, s["input"])[:, 0]
        values = read_accessor(doc, s["output"])
        if values.shape[1] != _PATHS[path]:
            raise ClipError(f"{path} output has {values.shape[1]} components", source=doc.path,
                            field=f"animations[{a}].samplers[{c['sampler']}]")
        out.append((node, path, times, values, s.get("interpolation", "LINEAR")))
    return out


def key_rate(times: list[np.ndarray]) -> float:
    """The keys' frame rate (Hz): 1 / the median key spacing, snapped to a whole number
    within 0.1% (float32 key times), clamped to [1, 1000]."""
    gaps = np.concatenate([np.diff(t) for t in times if len(t) > 1] or [np.array([1 / 30])])
    gaps = gaps[gaps > 1e-6]
    fps = 1.0 / float(np.median(gaps)) if len(gaps) else 30.0
    if abs(fps - round(fps)) <= 1e-3 * fps:
        fps = float(round(fps))
    return float(min(max(fps, 1.0), 1000.0))


def _joints(doc: GltfDoc) -> tuple[list[int], int | None]:
    """The joint nodes (the skin used by a mesh node, else the first, else every node) and
    the skin index."""
    skins, nodes = doc.items("skins"), doc.items("nodes")
    if not skins:
        return list(range(len(nodes))), None
    used = [n["skin"] for n in nodes if n.get("skin") is not None]
    skin = used[0] if used else 0
    return list(skins[skin]["joints"]), skin


def _rest(doc: GltfDoc, joints: list[int], skin: int | None, default_world: np.ndarray
          ) -> np.ndarray:
    """(J, 4, 4) rest world matrices: the bind pose when the skin has inverse bind matrices."""
    if skin is None or doc.items("skins")[skin].get("inverseBindMatrices") is None:
        return default_world[joints]
    ibm = read_accessor(doc, doc.items("skins")[skin]["inverseBindMatrices"]).reshape(-1, 4, 4)
    ibm = ibm.transpose(0, 2, 1)  # column-major storage
    mesh_nodes = [i for i, n in enumerate(doc.items("nodes")) if n.get("skin") == skin]
    place = default_world[mesh_nodes[0]] if mesh_nodes else np.eye(4)
    return place @ np.linalg.inv(ibm)


def _split(m: np.ndarray, doc: GltfDoc) -> tuple[np.ndarray, np.ndarray]:
    """World matrices (..., 4, 4) -> positions (..., 3) and rotations (..., 4, x y z w)."""
    r = m[..., :3, :3] / np.linalg.norm(m[..., :3, :3], axis=-2, keepdims=True)
    if np.any(np.linalg.det(r) < 0):
        raise ClipError("a joint has a mirrored (negative scale) transform", source=doc.path,
                        field="nodes")
    quat = Rotation.from_matrix(r.reshape(-1, 3, 3)).as_quat().reshape(*m.shape[:-2], 4)
    return m[..., :3, 3].copy(), quat


def gltf_motion(doc: GltfDoc, animation: str | None = None) -> SourceMotion:
    """World transforms of the skin's joints for one animation, sampled at its key rate."""
    a = pick_animation(doc, animation)
    chans = _channels(doc, a)
    if not chans:
        raise ClipError("the animation moves no node (no translation/rotation/scale channel)",
                        source=doc.path, field=f"animations[{a}]")
    t0 = min(float(c[2][0]) for c in chans)
    t1 = max(float(c[2][-1]) for c in chans)
    fps = key_rate([c[2] for c in chans])
    check_extent_of(doc, a, t1 - t0, fps)
    t = t0 + np.arange(int(np.floor((t1 - t0) * fps + 1e-3)) + 1) / fps
    trs = np.repeat(_default_locals(doc)[None], len(t), axis=0)
    slot = {"translation": slice(0, 3), "rotation": slice(3, 7), "scale": slice(7, 10)}
    for node, path, times, values, mode in chans:
        trs[:, node, slot[path]] = sample_channel(times, values, mode, path, t)
    world = _globals(doc, _matrices(trs))
    joints, skin = _joints(doc)
    default_world = _globals(doc, _matrices(_default_locals(doc)[None]))[0]
    rest_pos, rest_rot = _split(_rest(doc, joints, skin, default_world), doc)
    pos, rot = _split(world[:, joints], doc)
    names = _unique([doc.node_name(j) for j in joints])
    pos_of = {j: k for k, j in enumerate(joints)}
    parents = tuple(_joint_parent(doc, j, pos_of) for j in joints)
    info = {"animation": doc.animation_names[a], "animations": doc.animation_names,
            "skin": skin, "nodes": len(doc.items("nodes"))}
    return SourceMotion(tuple(names), parents, rest_pos, rest_rot, pos, rot, fps, doc.path,
                        "gltf", 1.0, info)


def _joint_parent(doc: GltfDoc, j: int, pos_of: dict[int, int]) -> int:
    p = doc.parents[j]
    while p >= 0 and p not in pos_of:
        p = doc.parents[p]
    return pos_of.get(p, -1)


def _unique(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for n in names:
        seen[n] = seen.get(n, 0) + 1
        out.append(n if seen[n] == 1 else f"{n}#{seen[n]}")
    return out


def load_gltf_clip(path: str | Path, *, animation: str | None = None, rig: str = "humanoid30",
                   bone_map: dict[str, str] | None = None, ground: bool = True,
                   limits: bool = True) -> Clip:
    """One animation of a .glb/.gltf file (None: the first) retargeted onto ``rig``
    (``limits``: clamped to the rig's joint limits, ``pipeline.clips.retarget.retarget``)."""
    motion = gltf_motion(read_gltf(path), animation)
    return retarget(motion, rig=rig, bone_map=bone_map, name=motion.info["animation"],
                    ground=ground, limits=limits)
