"""Load a character rig from ``rigs/<name>/``: a MuJoCo model plus a bone map (docs/design.md#rig).

A rig folder holds an MJCF file (bodies named by Unity Mecanim humanoid bones, one hinge per
actuated DOF, a free root) and ``bones.toml`` (bone -> body, joints, torque group, importance
k_j). Everything else here is derived from those two files, so a second rig needs no code.
"""

from __future__ import annotations

import functools
import tomllib
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from pipeline.errors import RigError, suggest
from pipeline.paths import rigs_dir
from pipeline.shipped import lookup


@dataclass(frozen=True)
class Bone:
    """One rig bone: its MuJoCo body, parent bone ('' for the root), hinge joints in order,
    torque group ('' for the root) and pose-goal importance k_j."""

    name: str
    body: str
    parent: str
    joints: tuple[str, ...]
    group: str
    importance: float


@dataclass(frozen=True, eq=False)
class Rig:
    """A loaded rig. Arrays are read-only; angles in radians, lengths in metres.

    joint_names: (J,) the actuated hinges in model order (J = 30 for humanoid30)
    joint_range: (J, 2) lower/upper limits
    joint_group: (J,) index into ``torque_groups``
    kp, kd: (J,) PD gains of the joint's servo (N m/rad, N m s/rad)
    bone_offset: (B, 3) rest offset of each bone from its parent bone (parent frame, Z up)
    """

    name: str
    folder: Path
    xml: str
    bones: tuple[Bone, ...]
    joint_names: tuple[str, ...]
    joint_range: np.ndarray
    joint_group: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    torque_groups: tuple[str, ...]
    torque_max: float
    head_bone: str
    chest_bone: str
    feet: tuple[str, ...]
    goal_rate: float
    bone_offset: np.ndarray

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def bone_names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.bones)

    @property
    def importance(self) -> np.ndarray:
        """(B,) k_j of every bone, in ``bones`` order."""
        return np.array([b.importance for b in self.bones])

    def bone(self, name: str) -> Bone:
        for b in self.bones:
            if b.name == name:
                return b
        raise RigError(f"unknown bone {name!r}{suggest(name, self.bone_names)}", field="bone")

    def base_model(self) -> mujoco.MjModel:
        """The rig alone on a ground plane (no obstacles)."""
        return mujoco.MjModel.from_xml_string(self.xml)

    def spec(self) -> mujoco.MjSpec:
        """A fresh, editable MjSpec of the rig (add obstacles, then compile)."""
        return mujoco.MjSpec.from_string(self.xml)


def available_rigs() -> list[str]:
    if not rigs_dir().is_dir():
        return []
    return sorted(p.name for p in rigs_dir().iterdir() if (p / "bones.toml").is_file())


@functools.lru_cache(maxsize=8)
def load_rig(name: str) -> Rig:
    """Load ``rigs/<name>/`` (cached per process). Unknown names raise ``RigError``."""
    folder = rigs_dir() / name
    bones_text, xml = lookup("rig", name) or rig_texts(name)
    try:
        meta = tomllib.loads(bones_text)
    except tomllib.TOMLDecodeError as exc:
        raise RigError(f"{folder / 'bones.toml'}: {exc}", field="rig") from exc
    info = meta["rig"]
    model = mujoco.MjModel.from_xml_string(xml)
    bones = tuple(Bone(name=k, body=v["body"], parent=v["parent"], joints=tuple(v["joints"]),
                       group=v["group"], importance=float(v["importance"]))
                  for k, v in meta["bones"].items())
    # bones in body-id order, so per-bone arrays are plain slices of MuJoCo's per-body arrays
    bones = tuple(sorted(bones, key=lambda b: model.body(b.body).id))
    return _assemble(name, folder, xml, model, bones, info)


def rig_texts(name: str) -> tuple[str, str]:
    """The texts of ``rigs/<name>/bones.toml`` and of the MJCF file it names (what
    ``load_rig`` reads, and what the driver ships to the workers: ``pipeline.shipped``)."""
    folder = rigs_dir() / name
    if not (folder / "bones.toml").is_file():
        valid = available_rigs()
        raise RigError(f"unknown rig {name!r}{suggest(name, valid)}; available: {', '.join(valid)}",
                       field="rig")
    bones_text = (folder / "bones.toml").read_text()
    try:
        model_file = tomllib.loads(bones_text)["rig"]["model"]
    except (tomllib.TOMLDecodeError, KeyError, TypeError) as exc:
        raise RigError(f"{folder / 'bones.toml'}: {exc}", field="rig") from exc
    return bones_text, (folder / model_file).read_text()


def _assemble(name, folder, xml, model, bones, info) -> Rig:
    groups = tuple(info["torque_groups"])
    joint_names, group_of = [], {}
    for b in bones:
        for j in b.joints:
            group_of[j] = groups.index(b.group)
    for a in range(model.nu):
        jid = model.actuator_trnid[a, 0]
        joint_names.append(model.joint(jid).name)
    missing = set(group_of) - set(joint_names)
    if missing or len(joint_names) != len(group_of):
        raise RigError(f"bones.toml and the MJCF disagree on joints: {sorted(missing)}", field="rig")
    jids = [model.joint(j).id for j in joint_names]
    if list(model.jnt_qposadr[jids]) != list(range(7, 7 + len(jids))):
        raise RigError("actuator i must drive the i-th hinge (qpos 7 + i)", field="rig")
    offsets = np.array([model.body(b.body).pos for b in bones])
    return Rig(
        name=name, folder=folder, xml=xml, bones=bones, joint_names=tuple(joint_names),
        joint_range=_ro(model.jnt_range[jids]),
        joint_group=_ro(np.array([group_of[j] for j in joint_names])),
        kp=_ro(model.actuator_gainprm[:, 0].copy()),
        kd=_ro(-model.actuator_biasprm[:, 2].copy()),
        torque_groups=groups, torque_max=float(info["torque_max"]),
        head_bone=info["vital"]["head"], chest_bone=info["vital"]["chest"],
        feet=tuple(info["feet"]), goal_rate=float(info["goal_rate"]), bone_offset=_ro(offsets))


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float if a.dtype.kind == "f" else a.dtype)
    a.setflags(write=False)
    return a
