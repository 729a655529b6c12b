"""The resolved manifest: as plain data, as TOML text, and its fingerprint.

``to_dict`` spells out everything the run depends on (every default applied, pairs expanded,
paths absolute); ``dumps_toml`` writes it as TOML (``manifest.resolved.toml``, itself a valid
manifest); ``fingerprint`` hashes it with the package version, replacing file paths by the
files' content hashes so a moved checkout still resumes but an edited clip does not.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
from functools import lru_cache
from pathlib import Path
from typing import Any

from pipeline.manifest.external import is_file_ref
from pipeline.manifest.model import AUTO, Manifest, RunSettings, TransitionDef

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def settings_dict(s: RunSettings) -> dict[str, Any]:
    """A transition's settings as plain data. ``balance`` and ``guess`` are left out where they
    are what "auto" gives a still transition (off), so those runs keep the ids they had before
    the settings existed; a moving transition always spells them out (off = false / "thesis").
    An unresolved "auto" (a RunSettings not from a loaded manifest) is written as such."""
    d = {"samples": s.samples, "random_samples": s.random_samples,
         "batch_size": s.batch_size, "control_points": s.control_points,
         "sigma": {n: AUTO if n in s.auto_sigmas else getattr(s.sigmas, n)
                   for n in s.sigmas.NAMES
                   if n in s.auto_sigmas
                   or not (n in s.sigmas.OPTIONAL and getattr(s.sigmas, n) == math.inf)},
         "velocity_window": s.velocity_window, "head_penalty": s.head_penalty,
         "chest_penalty": s.chest_penalty, "min_duration": s.min_duration}
    for key, value, off in (("balance", s.balance, False), ("guess", s.guess, "thesis")):
        if value is not None:
            d[key] = value if value == AUTO else _plain(value)
        elif s.moving:
            d[key] = off
    if s.tail is not None:  # off: left out, so runs without it keep the ids they had before it
        d["tail"] = s.tail if s.tail == AUTO else _plain(s.tail)
    if s.strength != 1.0:  # the rig's own: left out, so those runs keep their ids too
        d["strength"] = s.strength
    return d


def _plain(value) -> dict[str, Any]:
    """A balance or guess dataclass as data, without its optional fields that are off (0)."""
    d = dataclasses.asdict(value)
    for name in getattr(value, "OPTIONAL", ()):
        if d.get(name) == 0:
            del d[name]
    return d


def _transition_dict(t: TransitionDef) -> dict[str, Any]:
    d: dict[str, Any] = {"name": t.name, "from": t.source, "to": t.target,
                         "root_offset": list(t.root_offset), "heading": t.heading}
    if t.allow_same:
        d["allow_same"] = t.allow_same
    if not t.warm_start:  # written only when off, so older resolved manifests read the same
        d["warm_start"] = False
    d.update(settings_dict(t.settings))
    return d


def to_dict(m: Manifest) -> dict[str, Any]:
    """The manifest as TOML-ready plain data (a valid manifest on its own)."""
    env = {"boxes": [{"pos": list(b.pos), "size": list(b.size), "yaw": b.yaw}
                     for b in m.environment.boxes],
           "meshes": [{"path": x.path, "pos": list(x.pos), "yaw": x.yaw, "scale": x.scale}
                      for x in m.environment.meshes]}
    if m.allow_start_overlap:
        env["allow_start_overlap"] = m.allow_start_overlap
    states = {}
    for s in m.states:
        states[s.name] = {"clip": s.clip, "at": s.at}
        if s.bone_map:
            states[s.name]["bone_map"] = dict(s.bone_map)
        if s.boxes:
            states[s.name]["boxes"] = [{"pos": list(b.pos), "size": list(b.size), "yaw": b.yaw}
                                       for b in s.boxes]
    return {
        "name": m.name, "description": m.description, "rig": m.rig, "seed": m.seed,
        "footstep": m.footstep,
        "defaults": {"samplers": list(m.samplers), "repeats": m.repeats,
                     "retries": "auto" if m.retries is None else m.retries},
        "sampler": dict(m.sampler_options),
        "states": states,
        "transitions": [_transition_dict(t) for t in m.transitions],
        "environment": {k: v for k, v in env.items() if v},
        "schedules": [{"name": s.name, "vary": s.vary, "values": list(s.values),
                       "samplers": list(s.samplers), "repeats": s.repeats,
                       "transitions": list(s.transitions)} for s in m.schedules],
        "export": {"end": m.export_end, "cut": m.export_cut,
                   "skeleton": m.export_skeleton,
                   **({} if m.export_via else {"via": False})},  # the default left out
    }


def file_digest(path: str) -> str:
    """sha256 of a file's bytes (hex), cached per process by path, size and mtime."""
    st = Path(path).stat()
    return _digest(path, st.st_size, st.st_mtime_ns)


@lru_cache(maxsize=256)
def _digest(path: str, size: int, mtime_ns: int) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def content_key(ref: str) -> str:
    """A location-independent key for a clip reference or file path."""
    if not is_file_ref(ref):
        return f"builtin:{ref}"
    path, _, anim = ref.partition("#")
    return f"sha256:{file_digest(path)}" + (f"#{anim}" if anim else "")


def identity(value: Any) -> Any:
    """``value`` with every absolute file path replaced by its content key (recursively)."""
    if isinstance(value, dict):
        return {k: identity(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [identity(v) for v in value]
    if isinstance(value, str) and value.startswith("/") and Path(value.split("#")[0]).is_file():
        return content_key(value)
    return value


def canonical_json(value: Any) -> str:
    """Deterministic JSON (sorted keys, inf/nan spelled as strings)."""
    return json.dumps(_jsonable(value), sort_keys=True, separators=(",", ":"))


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def fingerprint(m: Manifest, version: str) -> str:
    """sha256 (hex) of the resolved manifest's identity and the package version."""
    d = to_dict(m)
    d.pop("description")
    d.pop("export")  # how clips are exported does not change the runs: keep resuming
    text = canonical_json({"manifest": identity(d), "version": version})
    return hashlib.sha256(text.encode()).hexdigest()


def dumps_toml(data: dict[str, Any], header: str = "") -> str:
    """Serialize nested dicts/lists of scalars as TOML (arrays of tables for lists of dicts)."""
    lines = [f"# {ln}" for ln in header.splitlines()]
    _emit_table([], data, lines)
    return "\n".join(lines).lstrip("\n") + "\n"


def _emit_table(path: list[str], d: dict[str, Any], out: list[str]) -> None:
    scalars = {k: v for k, v in d.items() if not isinstance(v, dict) and not _is_aot(v)}
    if path and (scalars or not d):
        out.append(f"\n[{'.'.join(_key(p) for p in path)}]")
    out.extend(f"{_key(k)} = {_value(v)}" for k, v in scalars.items())
    for k, v in d.items():
        if isinstance(v, dict):
            _emit_table(path + [k], v, out)
        elif _is_aot(v):
            for item in v:
                out.append(f"\n[[{'.'.join(_key(p) for p in path + [k])}]]")
                out.extend(f"{_key(ik)} = {_value(iv)}" for ik, iv in item.items())


def _is_aot(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(i, dict) for i in v)


def _key(k: str) -> str:
    return k if _BARE_KEY.match(k) else json.dumps(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else
                                                ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(i) for i in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(i)}" for k, i in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")
