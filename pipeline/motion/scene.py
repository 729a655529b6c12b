"""The simulated scene: the rig on a ground plane plus the manifest's obstacles
(docs/design.md#simulation).

Obstacles are boxes (centre, half-sizes, yaw) and meshes loaded with trimesh; each connected
component of a mesh becomes one convex MuJoCo mesh geom (MuJoCo collides meshes by their convex
hull, so splitting into components is the decomposition that keeps, e.g., an L-shaped wall
hollow). Every bone body gets a ``found`` contact sensor so the simulation knows, per step,
which bodies touch the world (vital collisions, ground-contact checks) without a Python loop
over contacts.
"""

from __future__ import annotations

import functools
from pathlib import Path

import mujoco
import numpy as np

from pipeline.errors import ConfigError
from pipeline.limits import MAX_MESH_BYTES, MAX_MESH_FACES, over
from pipeline.motion.spec import Environment, MeshProp
from pipeline.rig import Rig, load_rig
from pipeline.shipped import lookup

# 1/240 s: four physics steps per 60 Hz goal frame. The position servos' damping is integrated
# implicitly (implicitfast), so the stiff leg gains stay stable at this step; the contacts'
# solref time constant (0.01 s) must be at least two timesteps, which 1/120 s would break; a
# smaller step costs proportionally more. Held poses and the initial guess are tested stable.
TIMESTEP = 1.0 / 240.0
WORLD_CONTYPE, WORLD_CONAFFINITY = 1, 2
MESH_FORMATS = ("obj", "stl", "ply", "off", "glb", "gltf")  # trimesh reads these without extras


@functools.lru_cache(maxsize=32)
def build_model(rig_name: str, environment: Environment = Environment(),
                timestep: float = TIMESTEP) -> mujoco.MjModel:
    """Compile the scene for ``rig_name`` and ``environment`` (cached per process)."""
    rig = load_rig(rig_name)
    spec = rig.spec()
    spec.option.timestep = timestep
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    add_obstacles(spec, environment)
    for bone in rig.bones:
        spec.add_sensor(name=f"touch_{bone.name}", type=mujoco.mjtSensor.mjSENS_CONTACT,
                        objtype=mujoco.mjtObj.mjOBJ_BODY, objname=bone.body,
                        intprm=[1, 0, 1])  # dataspec=found, reduce none, num=1
    try:
        return spec.compile()
    except ValueError as exc:  # e.g. a mesh part too thin to have a volume
        message = " ".join(str(exc).split())[:200]
        raise ConfigError(f"MuJoCo cannot build the scene: {message}",
                          field="environment") from None


def add_obstacles(spec: mujoco.MjSpec, environment: Environment) -> None:
    """Add the environment's boxes and meshes to ``spec``'s world body (as the simulation
    sees them; the report's renderer uses this too)."""
    world = spec.worldbody
    for i, box in enumerate(environment.boxes):
        world.add_geom(name=f"box{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(box.size),
                       pos=list(box.pos), quat=list(_yaw_quat(box.yaw)),
                       contype=WORLD_CONTYPE, conaffinity=WORLD_CONAFFINITY,
                       rgba=[0.45, 0.42, 0.38, 1.0])
    for i, prop in enumerate(environment.meshes):
        _add_mesh(spec, world, i, prop)


def _yaw_quat(yaw_deg: float) -> np.ndarray:
    h = np.radians(yaw_deg) / 2
    return np.array([np.cos(h), 0.0, 0.0, np.sin(h)])


def read_mesh(path_text: str, field: str) -> tuple[np.ndarray, np.ndarray]:
    """The vertices (V, 3) and faces (F, 3) of the mesh file, as trimesh reads them (before a
    prop's scale). Raises ConfigError naming the file for a missing, too large, unknown or
    unreadable file."""
    import trimesh

    path = Path(path_text)
    if not path.is_file():
        raise ConfigError("mesh file not found", field=field, source=str(path))
    if path.stat().st_size > MAX_MESH_BYTES:
        raise ConfigError(over(path.stat().st_size, MAX_MESH_BYTES, "bytes for a mesh file"),
                          field=field, source=str(path))
    kind = path.suffix.lower().lstrip(".")
    if kind not in MESH_FORMATS:
        raise ConfigError(f"unknown mesh format {path.suffix!r}; expected one of "
                          f"{', '.join('.' + f for f in MESH_FORMATS)}", field=field,
                          source=str(path))
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)  # keep NaNs to refuse
        return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces)
    except Exception as exc:  # trimesh raises many types for unreadable files
        message = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise ConfigError(f"cannot read mesh: {message}", field=field,
                          source=str(path)) from None


def _add_mesh(spec: mujoco.MjSpec, world, index: int, prop: MeshProp) -> None:
    import trimesh

    path = Path(prop.path)
    field = f"environment.meshes[{index}].path"
    # a mesh the driver shipped with the run (pipeline.shipped), else the file
    verts, faces = lookup("mesh", prop.path) or read_mesh(prop.path, field)
    verts = verts * prop.scale
    if len(faces) > MAX_MESH_FACES:
        raise ConfigError(over(len(faces), MAX_MESH_FACES, "triangles for a mesh"), field=field,
                          source=str(path))
    if not np.all(np.isfinite(verts)):
        bad = int(np.argwhere(~np.isfinite(verts))[0, 0])
        raise ConfigError(f"vertex {bad + 1} is not finite (NaN or inf)", field=field,
                          source=str(path))
    if len(verts) < 4 or len(faces) < 4:
        raise ConfigError(f"mesh has no volume ({len(verts)} vertices, {len(faces)} faces; a "
                          "solid needs at least 4 of each)", field=field, source=str(path))
    if path.suffix.lower() in (".glb", ".gltf"):  # glTF is Y up; the scene is Z up
        verts = verts[:, [0, 2, 1]] * np.array([1.0, -1.0, 1.0])
    try:
        mesh = trimesh.Trimesh(verts, faces, process=True)
        # no hole filling (an open part's hull is the same, and trimesh would need networkx)
        parts = mesh.split(only_watertight=False, repair=False) or [mesh]
        for j, part in enumerate(parts):
            pts = np.asarray(part.vertices)
            if len(pts) < 4 or np.linalg.matrix_rank(pts - pts.mean(axis=0), tol=1e-6) < 3:
                raise ConfigError(f"part {j} of the mesh is flat (its points span no volume)",
                                  field=field, source=str(path))
        hulls = [part.convex_hull for part in parts]
    except ConfigError:
        raise
    except Exception as exc:  # qhull refuses degenerate parts
        message = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise ConfigError(f"cannot make the mesh's convex parts: {message}", field=field,
                          source=str(path)) from None
    for j, hull in enumerate(hulls):
        name = f"mesh{index}_{j}"
        spec.add_mesh(name=name, uservert=hull.vertices.ravel().tolist(),
                      userface=hull.faces.ravel().tolist())
        world.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name,
                       pos=list(prop.pos), quat=list(_yaw_quat(prop.yaw)),
                       contype=WORLD_CONTYPE, conaffinity=WORLD_CONAFFINITY,
                       rgba=[0.45, 0.42, 0.38, 1.0])


def touch_sensor_index(model: mujoco.MjModel, rig: Rig) -> np.ndarray:
    """(B,) sensordata addresses of the bones' contact sensors, in ``rig.bones`` order."""
    return np.array([model.sensor_adr[model.sensor(f"touch_{b.name}").id] for b in rig.bones])
