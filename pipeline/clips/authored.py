"""Authored keyframe clips in TOML (the built-in ``stand``, ``crouch``, ``walk``).

Format (angles in degrees, lengths in metres, Z up, the character faces +X)::

    name = "stand"
    rig = "humanoid30"
    fps = 60                      # rate the keys are resampled at
    interpolation = "cubic"       # "cubic" (C2, zero end velocity) | "periodic" | "linear"
    ground = true                 # lift each key's root so the lowest foot point is at z = 0

    [[keys]]
    t = 0.0
    root_pos = [0.0, 0.0, 0.97]   # z ignored when ground = true
    root_rot = [0.0, 0.0, 0.0]    # roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)
    joints = { LeftLowerLeg_flex = 5.0 }   # hinges not named are 0 (T-pose)
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import mujoco
import numpy as np
from scipy.interpolate import CubicSpline

from pipeline.clips.clip import Clip, check_extent
from pipeline.errors import ClipError, suggest
from pipeline.rig import Rig, load_rig

_TOP_KEYS = {"name", "rig", "fps", "interpolation", "ground", "keys", "description"}
_KEY_KEYS = {"t", "root_pos", "root_rot", "joints"}


def euler_to_quat(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(w, x, y, z) of Rz(yaw) Ry(pitch) Rx(roll), angles in radians."""
    q = np.zeros(4)
    mujoco.mju_euler2Quat(q, np.array([roll, pitch, yaw]), "XYZ")
    return q


def load_authored_clip(path: str | Path) -> Clip:
    """Read an authored TOML clip; errors name the file and the key."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise ClipError("clip file not found", source=str(path), field="clip") from None
    except UnicodeDecodeError:
        raise ClipError("not a UTF-8 text file", source=str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise ClipError(f"not valid TOML: {exc}", source=str(path)) from None
    except OSError as exc:
        raise ClipError(f"cannot read the file: {exc.strerror}", source=str(path)) from None
    _check_keys(doc, _TOP_KEYS, str(path), "")
    rig = load_rig(str(doc.get("rig", "humanoid30")))
    keys = doc.get("keys")
    if not isinstance(keys, list) or not keys:
        raise ClipError("expected at least one [[keys]] table", source=str(path), field="keys")
    times, frames = [], []
    for i, key in enumerate(keys):
        t, q = _parse_key(key, rig, str(path), f"keys[{i}]")
        times.append(t)
        frames.append(q)
    times = np.array(times)
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0) or times[0] != 0.0:
        raise ClipError("key times must start at 0 and increase", source=str(path), field="keys.t")
    fps = doc.get("fps", 60)
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not 0 < fps <= 1000:
        raise ClipError(f"expected a frame rate in (0, 1000] Hz, got {fps!r}", source=str(path),
                        field="fps")
    fps = float(fps)
    check_extent(float(times[-1]), int(round(times[-1] * fps)) + 1, source=str(path),
                 field="keys.t")
    frames = np.array(frames)
    if doc.get("ground", False):
        frames = ground_frames(rig, frames)
    kind = str(doc.get("interpolation", "cubic"))
    qpos = _interpolate(times, frames, fps, kind, str(path))
    return Clip(str(doc.get("name", path.stem)), rig.name, fps, qpos, source=str(path))


def _check_keys(table: dict, valid: set[str], source: str, where: str) -> None:
    for k in table:
        if k not in valid:
            raise ClipError(f"unknown key {k!r}{suggest(k, sorted(valid))}", source=source,
                            field=(where + "." + k).lstrip("."))


def _parse_key(key: dict, rig: Rig, source: str, where: str) -> tuple[float, np.ndarray]:
    if not isinstance(key, dict):
        raise ClipError(f"expected a table ([[keys]]), got {key!r}"[:120], source=source,
                        field=where)
    _check_keys(key, _KEY_KEYS, source, where)
    if not isinstance(key.get("joints", {}), dict):
        raise ClipError("expected a table of joint = degrees", source=source,
                        field=f"{where}.joints")
    try:
        t = float(key["t"])
        pos = np.array(key.get("root_pos", [0.0, 0.0, 0.0]), dtype=float).reshape(3)
        rot = np.radians(np.array(key.get("root_rot", [0.0, 0.0, 0.0]), dtype=float).reshape(3))
    except (KeyError, TypeError, ValueError) as exc:
        raise ClipError(f"expected t, root_pos [3], root_rot [3] numbers ({exc})", source=source,
                        field=where) from None
    q = np.zeros(7 + rig.n_joints)
    q[:3], q[3:7] = pos, euler_to_quat(*rot)
    for name, value in dict(key.get("joints", {})).items():
        if name not in rig.joint_names:
            raise ClipError(f"unknown joint {name!r}{suggest(name, rig.joint_names)}",
                            source=source, field=f"{where}.joints")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ClipError(f"expected degrees (a number), got {value!r}", source=source,
                            field=f"{where}.joints.{name}")
        q[7 + rig.joint_names.index(name)] = np.radians(float(value))
    return t, q


def ground_frames(rig: Rig, frames: np.ndarray) -> np.ndarray:
    """Shift each frame's root height so the lowest point of the feet is at z = 0."""
    model = rig.base_model()
    data = mujoco.MjData(model)
    out = frames.copy()
    for i, q in enumerate(frames):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out[i, 2] -= lowest_foot_point(rig, model, data)
    return out


def lowest_foot_point(rig: Rig, model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Lowest world z (m) of the corners of the rig's foot boxes, after ``mj_kinematics``."""
    low = np.inf
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    for foot in rig.feet:
        body = model.body(foot).id
        for g in range(model.ngeom):
            if model.geom_bodyid[g] != body:
                continue
            corners = signs * model.geom_size[g]
            world = data.geom_xpos[g] + corners @ data.geom_xmat[g].reshape(3, 3).T
            low = min(low, float(world[:, 2].min()))
    return low


def _interpolate(times, frames, fps, kind, source) -> np.ndarray:
    if kind not in ("cubic", "periodic", "linear"):
        raise ClipError(f"unknown interpolation {kind!r}; expected cubic, periodic or linear",
                        source=source, field="interpolation")
    n = int(round(times[-1] * fps)) + 1
    t = np.minimum(np.arange(n) / fps, times[-1])
    if len(times) == 1:
        return np.repeat(frames, n, axis=0)
    quats = frames[:, 3:7].copy()
    for i in range(1, len(quats)):  # one hemisphere, so component splines take the short arc
        if np.dot(quats[i], quats[i - 1]) < 0:
            quats[i] = -quats[i]
    vals = np.concatenate([frames[:, :3], quats, frames[:, 7:]], axis=1)
    if kind == "linear":
        out = np.stack([np.interp(t, times, vals[:, c]) for c in range(vals.shape[1])], axis=1)
    else:
        bc = "periodic" if kind == "periodic" else "clamped"
        if bc == "periodic" and not np.allclose(vals[0, 2:], vals[-1, 2:]):
            raise ClipError("periodic interpolation needs the last key to repeat the first "
                            "(except root x, y)", source=source, field="keys")
        if bc == "periodic":  # forward travel is a drift plus a periodic part
            drift = np.outer(times, (vals[-1, :2] - vals[0, :2]) / times[-1])
            spline = CubicSpline(times, vals - np.pad(drift, ((0, 0), (0, vals.shape[1] - 2))),
                                 bc_type="periodic")
            out = spline(t)
            out[:, :2] += np.outer(t, (vals[-1, :2] - vals[0, :2]) / times[-1])
        else:
            out = CubicSpline(times, vals, bc_type=bc)(t)
    out[:, 3:7] /= np.linalg.norm(out[:, 3:7], axis=1, keepdims=True)
    return out
