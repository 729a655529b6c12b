"""The transition graph as one library for an engine: ``clips/library.glb`` + ``clips/graph.json``.

``library.glb`` holds the rig once (skeleton, skin, mesh, as in every exported GLB) and every
clip of the graph as a named animation:

- ``state:<name>`` for each state of the manifest: its whole source clip on the rig, resampled
  to the export frame rate and clamped to the rig's limits (the engine loops or plays it; the
  transitions leave and enter it at the times ``graph.json`` gives);
- ``<from>-><to>`` for each exported transition (its own name when it is not ``<from>-<to>``):
  the keyframes of ``clips/<transition>/transition.glb`` copied as they are, so the library and
  the single files play exactly the same motion: the physics clip, or the inertialized
  crossfade where that ships (``shipped``).

``graph.json`` (schema 1; times in seconds)::

    schema, package_version, run, rig, library, fps,
    states: {name: {animation, clip, time, duration}},
    transitions: [{name, from, to, file, animation, duration, leave_time, enter_time,
                   fitness, status, verdict, shipped, falls, metrics, self_penetration_bodies,
                   checks, via}],
    missing: [{name, reason}]     transitions without an exported clip (no run finished ok,
                                  or the export failed)
    missing_states: [{name, reason}]   states whose clip could not be loaded (not in the library)

``verdict`` ... ``checks`` are the export's quality record of the transition, copied from its
sidecar (``pipeline.quality.record``): which clip ships and why, each check with its value and
limit; ``via`` the still state a composite passes through (``via.py``), null for none. Both files are written atomically; ``write_library`` reads only the run directory
(resolved manifest, the exported transitions' GLB and JSON sidecars).
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import pipeline
from pipeline.errors import PipelineError, StoreError
from pipeline.errors import ValidationError as ExportError
from pipeline.export.glb import FLOAT, _Packer, gltf_document

from pipeline.export.graphfile import GRAPH, read_graph, write_graph  # noqa: F401

SCHEMA = 1
RECORD_KEYS = ("verdict", "shipped", "falls", "metrics", "self_penetration_bodies", "checks",
               "via")
LIBRARY = "library.glb"
_WIDTH = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}


def animation_name(name: str, source: str, target: str) -> str:
    """``stand->crouch`` for a default-named transition, else the transition's own name."""
    return f"{source}->{target}" if name == f"{source}-{target}" else name


def read_glb(path: Path) -> tuple[dict, bytes]:
    """(JSON document, binary chunk) of a GLB file this package wrote."""
    data = path.read_bytes()
    magic, _, total = struct.unpack_from("<4sII", data, 0)
    json_len, kind = struct.unpack_from("<I4s", data, 12)
    if magic != b"glTF" or kind != b"JSON" or total != len(data):
        raise ExportError(f"{path}: not a GLB file")
    doc = json.loads(data[20:20 + json_len])
    bin_at = 20 + json_len
    bin_len, _ = struct.unpack_from("<I4s", data, bin_at)
    return doc, data[bin_at + 8:bin_at + 8 + bin_len]


def _accessor(doc: dict, blob: bytes, index: int) -> np.ndarray:
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    if acc["componentType"] != FLOAT:
        raise ExportError(f"animation accessor {index} is not float")
    width = _WIDTH[acc["type"]]
    arr = np.frombuffer(blob, np.float32, acc["count"] * width,
                        view.get("byteOffset", 0) + acc.get("byteOffset", 0))
    return arr.reshape(acc["count"], width)


def copy_animation(pack: _Packer, path: Path, name: str, n_nodes: int) -> tuple[dict, float]:
    """The one animation of ``path`` re-packed into ``pack`` under ``name``; its duration (s)."""
    doc, blob = read_glb(path)
    if len(doc.get("animations", [])) != 1:
        raise ExportError(f"{path}: expected one animation, found {len(doc.get('animations', []))}")
    anim, moved = doc["animations"][0], {}
    samplers = []
    for s in anim["samplers"]:
        for key in ("input", "output"):
            if s[key] not in moved:
                moved[s[key]] = pack.add(_accessor(doc, blob, s[key]), FLOAT,
                                         minmax=key == "input")
        samplers.append({"input": moved[s["input"]], "output": moved[s["output"]],
                         "interpolation": s.get("interpolation", "LINEAR")})
    if any(c["target"]["node"] >= n_nodes for c in anim["channels"]):
        raise ExportError(f"{path}: animates a node the library's rig does not have")
    duration = float(pack.accessors[samplers[0]["input"]]["max"][0])
    return {"name": name, "samplers": samplers, "channels": anim["channels"]}, duration


@dataclass(frozen=True)
class StateRef:
    """A state as the resolved manifest writes it: clip reference, time (s), bone map."""

    name: str
    clip: str
    at: float
    bone_map: tuple[tuple[str, str], ...] = ()


def resolved_states(run_dir: Path) -> tuple[str, str, list[StateRef]]:
    """(manifest name, rig, states) read from ``manifest.resolved.toml`` as plain TOML, so a
    state whose clip file has moved since the run does not stop the others."""
    import tomllib

    path = run_dir / "manifest.resolved.toml"
    if not path.is_file():
        raise StoreError(f"{run_dir} is not a run directory (no manifest.resolved.toml)")
    data = tomllib.loads(path.read_text())
    states = [StateRef(name, str(st["clip"]), float(st.get("at", 0.0)),
                       tuple(sorted(dict(st.get("bone_map") or {}).items())))
              for name, st in data.get("states", {}).items()]
    return str(data.get("name", run_dir.name)), str(data.get("rig", "humanoid30")), states


def state_clip(state: StateRef, rig: str, fps: float):
    """The state's whole source clip on ``rig``, resampled to ``fps`` and clamped to limits."""
    from pipeline.clips import Clip, load_clip
    from pipeline.export.preview import clamp_to_limits

    src = load_clip(state.clip, rig=rig, bone_map=dict(state.bone_map) or None)
    n = int(np.floor(src.duration * fps + 1e-9)) + 1
    qpos = np.array([src.sample(min(k / fps, src.duration)) for k in range(n)])
    return clamp_to_limits(Clip(f"state:{state.name}", rig, fps, qpos, src.source))[0]


def _state_clips(states: list[StateRef], rig: str, fps: float):
    """(state, clip) of every state whose clip loads; (name, reason) of the others."""
    ok, missing = [], []
    for st in states:
        try:
            ok.append((st, state_clip(st, rig, fps)))
        except PipelineError as exc:  # e.g. the clip file moved since the run
            missing.append({"name": st.name, "reason": str(exc)})
    return ok, missing


def _clip_label(ref: str) -> str:
    path, sep, anim = ref.partition("#")
    return Path(path).name + sep + anim


def _entries(run_dir: Path, exported) -> list[tuple[dict, Path]]:
    """(sidecar, transition.glb path) of each exported transition that has a GLB."""
    out = []
    for e in exported:
        glb, meta = e.files.get("transition.glb"), e.files.get("transition.json")
        if glb is not None and meta is not None and glb.is_file():
            out.append((json.loads(meta.read_text()), glb))
    return out


def library_documents(run_dir: Path, exported, skipped, *, fps: float, skeleton: str = "rig"
                      ) -> tuple[bytes, dict]:
    """The library GLB's bytes and the graph.json dict for an export of ``run_dir``; with
    ``skeleton="source"`` on the states' glTF character (``on_source.library_base``)."""
    from pipeline.export.glb import glb_container

    run_name, rig, refs = resolved_states(run_dir)
    if skeleton == "source":
        from pipeline.export.on_source import library_base

        doc, blob, durations, missing_states = library_base(refs, rig, fps)
        states = [(st, _Duration(f"state:{st.name}", d)) for st, d in durations]
    else:
        states, missing_states = _state_clips(refs, rig, fps)
        clips = [c for _, c in states]
        doc, blob = gltf_document(clips) if clips else _rig_only(rig)
    pack = _Packer()
    pack.blob, pack.views, pack.accessors = bytearray(blob), doc["bufferViews"], doc["accessors"]
    graph = {"schema": SCHEMA, "package_version": pipeline.__version__, "run": run_name,
             "rig": rig, "library": LIBRARY, "fps": fps,
             **({"skeleton": {"kind": "source", "file": _clip_label(refs[0].clip).split("#")[0]}}
                if skeleton == "source" else {}),
             "states": {st.name: {"animation": c.name, "clip": _clip_label(st.clip),
                                  "time": st.at, "duration": c.duration} for st, c in states},
             "transitions": [], "missing": [{"name": n, "reason": r} for n, r in skipped],
             "missing_states": missing_states}
    n_nodes = len(doc["nodes"])
    for meta, glb in _entries(run_dir, exported):
        src, dst = meta["source"], meta["target"]
        name = animation_name(meta["transition"], src["state"], dst["state"])
        anim, duration = copy_animation(pack, glb, name, n_nodes)
        doc["animations"].append(anim)
        graph["transitions"].append({
            "name": meta["transition"], "from": src["state"], "to": dst["state"],
            "file": glb.relative_to(run_dir / "clips").as_posix(), "animation": name,
            "duration": duration, "leave_time": src["leave_time"],
            "enter_time": dst["enter_time"], "fitness": meta.get("fitness"),
            "status": meta.get("status", "ok"),
            **{k: meta.get(k) for k in RECORD_KEYS}})
    names = [a["name"] for a in doc["animations"]]
    if len(set(names)) != len(names):
        raise ExportError(f"animation names collide in the library: {sorted(names)}")
    doc["buffers"] = [{"byteLength": len(pack.blob)}]
    return glb_container(doc, bytes(pack.blob)), graph


@dataclass(frozen=True)
class _Duration:
    """A state animation's name and duration (s), as graph.json lists it."""

    name: str
    duration: float


def _rig_only(rig: str) -> tuple[dict, bytes]:
    """The rig without animations (a graph whose state clips all failed to load)."""
    from pipeline.clips import Clip
    from pipeline.rig import load_rig

    r = load_rig(rig)
    rest = np.zeros((1, 7 + r.n_joints))
    rest[0, 3] = 1.0
    doc, blob = gltf_document([Clip("rest", rig, 30.0, rest)])
    return {**doc, "animations": []}, blob


def _gltf_states(run_dir: Path) -> bool:
    """Whether the run's states come from a glTF file (the first state's clip)."""
    refs = resolved_states(run_dir)[2]
    return bool(refs) and refs[0].clip.partition("#")[0].lower().endswith((".glb", ".gltf"))


def write_library(run_dir: str | Path, exported, skipped=(), *, fps: float = 30.0,
                  skeleton: str = "rig") -> Path:
    """Write ``clips/library.glb`` and ``clips/graph.json``; returns the library's path.
    skeleton: "source" puts the library on the states' glTF character (a BVH character's
    library stays on the rig: it has no mesh to show)."""
    from pipeline.store import atomic_write_bytes

    run_dir = Path(run_dir)
    data, graph = library_documents(run_dir, exported, list(skipped), fps=fps,
                                    skeleton=skeleton if _gltf_states(run_dir) else "rig")
    path = run_dir / "clips" / LIBRARY
    atomic_write_bytes(path, data)
    write_graph(run_dir, graph)
    return path
