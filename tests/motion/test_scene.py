"""The scene: obstacles from the manifest (boxes, trimesh meshes) in the simulated world."""

import dataclasses

import mujoco
import pytest
import trimesh

from pipeline.errors import ConfigError
from pipeline.motion import Box, ClipState, Environment, MeshProp, TransitionSpec, build_problem
from pipeline.motion.scene import build_model


def _wall(tmp_path):
    path = tmp_path / "wall.obj"
    # two separate blocks in one file: each becomes its own convex mesh geom
    parts = [trimesh.creation.box(extents=(0.2, 1.0, 1.0)),
             trimesh.creation.box(extents=(0.2, 1.0, 1.0))]
    parts[1].apply_translation((0.0, 2.0, 0.0))
    trimesh.util.concatenate(parts).export(path)
    return str(path)


def test_boxes_and_meshes_become_collidable_geoms(tmp_path):
    env = Environment(boxes=(Box((1.0, 0.0, 0.5), (0.1, 0.5, 0.5), yaw=30.0),),
                      meshes=(MeshProp(_wall(tmp_path), pos=(-1.0, 0.0, 0.5)),))
    model = build_model("humanoid30", env)
    kinds = [model.geom_type[g] for g in range(model.ngeom) if model.geom_bodyid[g] == 0]
    assert kinds.count(mujoco.mjtGeom.mjGEOM_BOX) == 1
    assert kinds.count(mujoco.mjtGeom.mjGEOM_MESH) == 2
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mesh = model.geom("mesh0_0").id
    assert data.geom_xpos[mesh][0] == pytest.approx(-1.0, abs=1e-6)
    # the world collides with the character, never with itself
    box = model.geom("box0").id
    assert model.geom_contype[box] & model.geom_conaffinity[model.geom("Head_geom1").id]


def test_a_wall_in_front_of_the_head_is_a_vital_collision():
    """A thin wall just in front of where the head is at the free run's cut: the head hits it,
    and mu_D counts the head's multiplier (thesis eq. 8.11-8.12)."""
    spec = TransitionSpec(source=ClipState("stand", 1.0), target=ClipState("crouch", 0.0))
    free = build_problem(spec)
    rollout = free.simulate(free.initial_guess()[None])[0]
    result = free.score(rollout)
    head = free.rig.bone_names.index("Head")
    assert result.mu_D == 0.0 and not rollout.touching[:, head].any()
    hx, hy, hz = rollout.body_pos[result.i_max, head]
    wall = Environment(boxes=(Box((hx + 0.12, hy, hz), (0.05, 0.3, 0.3)),))
    blocked = build_problem(dataclasses.replace(spec, environment=wall))
    ro = blocked.simulate(blocked.initial_guess()[None])[0]
    r = blocked.score(ro)
    assert ro.touching[: r.i_max + 1, head].any()
    assert r.mu_D == 1.0 and r.fitness < result.fitness


def test_unreadable_mesh_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.obj"
    bad.write_text("# nothing here\n")
    with pytest.raises(ConfigError, match="bad.obj"):
        build_model("humanoid30", Environment(meshes=(MeshProp(str(bad)),)))
