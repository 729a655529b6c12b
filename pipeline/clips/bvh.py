"""BVH (Biovision hierarchy) import: a parser, forward kinematics, and ``load_bvh_clip``.

Supported: any per-joint rotation order (the order the rotation channels are listed in:
``Zrotation Xrotation Yrotation`` means R = Rz Rx Ry, applied intrinsically), 3- or 6-channel
joints (and any subset of position/rotation channels), ``End Site`` blocks, zero-length joints,
Windows or Unix line endings, joint names with spaces. Position channels *replace* the joint's
OFFSET on that axis (the root's position channels are its position in the file's world), as
Blender and three.js read them. Angles are degrees; lengths are in the file's units, which
``scale`` (metres per unit) gives, or ``retarget.guess_unit`` guesses from the hip height.

Every error is a ``ClipError`` naming the file and the line (``field="line 12"``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.clips.clip import Clip, check_extent
from pipeline.clips.retarget import SourceMotion, retarget
from pipeline.errors import ClipError

CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
_CHANNEL_KEY = {c.lower(): c for c in CHANNELS}


@dataclass(frozen=True)
class BvhJoint:
    """One joint: ``offset`` (3,) from the parent (file units), ``channels`` in file order,
    ``first`` the column of its first channel in a frame row, ``end_site`` offset or None."""

    name: str
    parent: int
    offset: tuple[float, float, float]
    channels: tuple[str, ...]
    first: int
    end_site: tuple[float, float, float] | None = None

    @property
    def rotation_order(self) -> str:
        """Axes of the rotation channels in order, e.g. ``ZXY`` (scipy intrinsic order)."""
        return "".join(c[0] for c in self.channels if c.endswith("rotation"))


@dataclass(frozen=True, eq=False)
class BvhFile:
    """A parsed BVH file: joints in file (depth-first) order, frames (F, C), frame time (s)."""

    path: str
    joints: tuple[BvhJoint, ...]
    frames: np.ndarray
    frame_time: float

    @property
    def fps(self) -> float:
        """1 / frame time, snapped to a whole number within 1e-4 (0.0333333 s -> 30 Hz)."""
        fps = 1.0 / self.frame_time
        return float(round(fps)) if abs(fps - round(fps)) <= 1e-4 * fps else fps


class _Tokens:
    """Whitespace tokens with their (1-based) line numbers, and a cursor."""

    def __init__(self, text: str, path: str):
        self.path = path
        self.items = [(tok, n) for n, line in enumerate(text.splitlines(), 1) for tok in line.split()]
        self.i = 0
        self.last_line = len(text.splitlines())

    def error(self, message: str, line: int | None = None) -> ClipError:
        if line is None:
            line = self.items[self.i][1] if self.i < len(self.items) else self.last_line
        return ClipError(message, source=self.path, field=f"line {line}")

    def next(self, what: str) -> tuple[str, int]:
        if self.i >= len(self.items):
            raise self.error(f"file ends early (truncated?): expected {what}")
        self.i += 1
        return self.items[self.i - 1]

    def expect(self, word: str) -> int:
        tok, line = self.next(repr(word))
        if tok.lower() != word.lower():
            raise self.error(f"expected {word!r}, found {tok!r}", line)
        return line

    def number(self, what: str) -> float:
        tok, line = self.next(what)
        try:
            value = float(tok)
        except ValueError:
            raise self.error(f"expected a number ({what}), found {tok!r}", line) from None
        if not np.isfinite(value):
            raise self.error(f"{what} is not finite: {tok!r}", line)
        return value

    def rest_of_line(self, line: int) -> str:
        words = []
        while self.i < len(self.items) and self.items[self.i][1] == line:
            words.append(self.items[self.i][0])
            self.i += 1
        return " ".join(words)


def read_bvh(path: str | Path) -> BvhFile:
    """Parse a BVH file (hierarchy and motion)."""
    path = Path(path)
    text = _read_text(path)
    toks = _Tokens(text, str(path))
    if not toks.items or toks.items[0][0].upper() != "HIERARCHY":
        raise ClipError("not a BVH file: expected 'HIERARCHY' on the first line (and not a "
                        "glTF file either)", source=str(path), field="line 1")
    toks.next("HIERARCHY")
    line = toks.expect("ROOT")
    joints: list[BvhJoint] = []
    _parse_joint(toks, toks.rest_of_line(line), -1, joints, line)
    toks.expect("MOTION")
    toks.expect("Frames:")
    n_frames = toks.number("the frame count")
    if n_frames < 1 or n_frames != int(n_frames):
        raise toks.error(f"the frame count must be a whole number >= 1, got {n_frames:g}",
                         toks.items[toks.i - 1][1])
    toks.expect("Frame")
    toks.expect("Time:")
    frame_time = toks.number("the frame time")
    if frame_time <= 0:
        raise toks.error(f"the frame time must be > 0 s, got {frame_time:g}",
                         toks.items[toks.i - 1][1])
    check_extent((n_frames - 1) * frame_time, int(n_frames), source=str(path),
                 field=f"line {toks.items[toks.i - 1][1]}")
    n_channels = sum(len(j.channels) for j in joints)
    frames = _parse_frames(toks, int(n_frames), n_channels)
    return BvhFile(str(path), tuple(joints), frames, frame_time)


def _read_text(path: Path) -> str:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ClipError(f"cannot read the file: {exc.strerror}", source=str(path)) from None
    if data[:4] == b"glTF" or b"\x00" in data[:1024]:
        raise ClipError("not a BVH file (binary data)", source=str(path), field="line 1")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


MAX_DEPTH = 200  # joints nested in one another (a humanoid has about 10)


def _parse_joint(toks: _Tokens, name: str, parent: int, joints: list[BvhJoint], line: int,
                 depth: int = 0) -> None:
    if not name:
        raise toks.error("a joint needs a name", line)
    if depth > MAX_DEPTH:
        raise toks.error(f"joints nested more than {MAX_DEPTH} deep", line)
    toks.expect("{")
    toks.expect("OFFSET")
    offset = tuple(toks.number("an OFFSET value") for _ in range(3))
    channels: tuple[str, ...] = ()
    first = sum(len(j.channels) for j in joints)
    if toks.i < len(toks.items) and toks.items[toks.i][0].upper() == "CHANNELS":
        channels = _parse_channels(toks)
    me = len(joints)
    joints.append(BvhJoint(name, parent, offset, channels, first))  # type: ignore[arg-type]
    while True:
        tok, tline = toks.next("'JOINT', 'End Site' or '}'")
        key = tok.upper()
        if key == "}":
            return
        if key == "JOINT":
            _parse_joint(toks, toks.rest_of_line(tline), me, joints, tline, depth + 1)
        elif key == "END":
            toks.expect("Site")
            toks.expect("{")
            toks.expect("OFFSET")
            site = tuple(toks.number("an End Site OFFSET value") for _ in range(3))
            toks.expect("}")
            j = joints[me]
            joints[me] = BvhJoint(j.name, j.parent, j.offset, j.channels, j.first, site)  # type: ignore[arg-type]
        else:
            raise toks.error(f"expected 'JOINT', 'End Site' or '}}' in joint {name!r}, found {tok!r}",
                             tline)


def _parse_channels(toks: _Tokens) -> tuple[str, ...]:
    _, line = toks.next("CHANNELS")
    count = toks.number("the channel count")
    if count != int(count) or not 0 <= count <= 6:
        raise toks.error(f"a joint has 0 to 6 channels, got {count:g}", line)
    names = []
    for _ in range(int(count)):
        tok, tline = toks.next("a channel name")
        key = _CHANNEL_KEY.get(tok.lower())
        if key is None:
            raise toks.error(f"unknown channel {tok!r} (expected {', '.join(CHANNELS)}); the "
                             f"channel count says {int(count)}", tline)
        names.append(key)
    rot = [c[0] for c in names if c.endswith("rotation")]
    if len(set(rot)) != len(rot):
        raise toks.error(f"unknown rotation order {''.join(rot)!r}: each of X, Y, Z may appear "
                         "once", line)
    if len(set(names)) != len(names):
        raise toks.error(f"repeated channel in {' '.join(names)}", line)
    return tuple(names)


def _parse_frames(toks: _Tokens, n_frames: int, n_channels: int) -> np.ndarray:
    """Frame rows: one line per frame, each with exactly ``n_channels`` numbers."""
    rows: dict[int, list[str]] = {}
    for tok, line in toks.items[toks.i:]:
        rows.setdefault(line, []).append(tok)
    lines = sorted(rows)
    if len(lines) < n_frames:
        last = lines[-1] if lines else toks.last_line
        raise toks.error(f"truncated: the header says {n_frames} frames, the file has "
                         f"{len(lines)}", last)
    if len(lines) > n_frames:
        raise toks.error(f"{len(lines)} frame lines, but the header says Frames: {n_frames}",
                         lines[n_frames])
    out = np.empty((n_frames, n_channels))
    for k, line in enumerate(lines):
        values = rows[line]
        if len(values) != n_channels:
            raise toks.error(f"frame {k} has {len(values)} values, but the hierarchy declares "
                             f"{n_channels} channels", line)
        try:
            out[k] = np.array(values, dtype=float)
        except ValueError:
            bad = next(v for v in values if not _is_number(v))
            col = values.index(bad)
            raise toks.error(f"frame {k}, value {col + 1}: {bad!r} is not a number", line) from None
    if not np.all(np.isfinite(out)):
        k = int(np.argwhere(~np.isfinite(out))[0, 0])
        raise toks.error(f"frame {k} holds a non-finite value", lines[k])
    return out


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def bvh_motion(bvh: BvhFile, *, scale: float | None = None) -> SourceMotion:
    """World positions (file units) and rotations of every joint, per frame and at rest."""
    F, N = len(bvh.frames), len(bvh.joints)
    pos, rot = np.zeros((F, N, 3)), np.zeros((F, N, 4))
    rest_pos = np.zeros((N, 3))
    world: list[Rotation] = []
    for i, j in enumerate(bvh.joints):
        local_rot, local_t = _local(j, bvh.frames)
        if j.parent < 0:
            world.append(local_rot)
            pos[:, i] = local_t
            rest_pos[i] = j.offset
        else:
            world.append(world[j.parent] * local_rot)
            pos[:, i] = pos[:, j.parent] + world[j.parent].apply(local_t)
            rest_pos[i] = rest_pos[j.parent] + np.array(j.offset)
        rot[:, i] = world[i].as_quat()
    rest_rot = np.tile([0.0, 0.0, 0.0, 1.0], (N, 1))
    info = {"end_sites": sum(j.end_site is not None for j in bvh.joints),
            "channels": int(bvh.frames.shape[1]), "frame_time": bvh.frame_time}
    tips = tuple((i, rest_pos[i] + np.array(j.end_site)) for i, j in enumerate(bvh.joints)
                 if j.end_site is not None)
    return SourceMotion(tuple(j.name for j in bvh.joints), tuple(j.parent for j in bvh.joints),
                        rest_pos, rest_rot, pos, rot, bvh.fps, bvh.path, "bvh", scale, info,
                        tips)


def _local(j: BvhJoint, frames: np.ndarray) -> tuple[Rotation, np.ndarray]:
    """(F,) local rotations and (F, 3) local translations of joint ``j``."""
    F = len(frames)
    t = np.tile(np.array(j.offset, dtype=float), (F, 1))
    rot_cols = []
    for k, ch in enumerate(j.channels):
        if ch.endswith("position"):
            t[:, "XYZ".index(ch[0])] = frames[:, j.first + k]
        else:
            rot_cols.append(j.first + k)
    if not rot_cols:
        return Rotation.identity(F), t
    return Rotation.from_euler(j.rotation_order, frames[:, rot_cols], degrees=True), t


def load_bvh_clip(path: str | Path, *, rig: str = "humanoid30",
                  bone_map: dict[str, str] | None = None, scale: float | None = None,
                  ground: bool = True, limits: bool = True) -> Clip:
    """Read a BVH file and retarget it onto ``rig`` (see ``pipeline.clips.retarget``).

    scale: metres per file unit (None: guessed from the hip height; it only matters when the
    legs are not mapped, since the root is otherwise scaled to the rig's leg length).
    limits: clamped to the rig's joint limits (False: the file's angles beyond them).
    """
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise ClipError(f"scale must be > 0 metres per unit, got {scale}", source=str(path),
                        field="scale")
    motion = bvh_motion(read_bvh(path), scale=scale)
    return retarget(motion, rig=rig, bone_map=bone_map, name=Path(path).stem, ground=ground,
                    limits=limits)
