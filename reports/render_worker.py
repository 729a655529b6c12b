"""Offscreen MuJoCo rendering in its own process: ``python -m reports.render_worker JOB OUT``.

``MUJOCO_GL`` (egl or osmesa) must be set before ``mujoco`` is first imported, and a failing
OpenGL stack can crash a process, so the report renders here, in a child process whose
environment the parent sets (``reports.render``). JOB is an ``.npz`` (plain arrays):

    specs (M,) str            spec_json of each scene (obstacles come from it)
    n_shots ()                number of shots
    shot<i>_model ()          index into specs
    shot<i>_qpos (N, 7 + J)   frames to render
    shot<i>_cam (6,)          lookat x y z (m), distance (m), azimuth, elevation (deg)
    shot<i>_size (2,)         width, height (px)

OUT gets ``shot<i>`` (N, H, W, 3) uint8 and ``backend``. The scene is the rig with the run's
obstacles plus presentation-only changes (a gradient sky, a checker floor, left limbs blue and
right limbs orange); shadows and reflections are off (about 10x faster on a software
rasterizer).
"""

from __future__ import annotations

import os
import sys

import numpy as np

LEFT_RGBA, RIGHT_RGBA, TRUNK_RGBA = [0.45, 0.6, 0.85, 1], [0.93, 0.6, 0.38, 1], [0.86, 0.84, 0.8, 1]
FOOT_RGBA = [0.25, 0.27, 0.32, 1]


def limb_rgba(body_name: str, is_foot: bool) -> list[float]:
    """Presentation colour of a body: feet dark, left limbs blue, right orange, trunk light."""
    if is_foot:
        return FOOT_RGBA
    if body_name.startswith("Left"):
        return LEFT_RGBA
    if body_name.startswith("Right"):
        return RIGHT_RGBA
    return TRUNK_RGBA


def render_model(spec_json: str):
    """The MuJoCo model used for pictures of a transition's scene."""
    import mujoco

    from pipeline.jobs import spec_from_json
    from pipeline.rig import load_rig

    spec = spec_from_json(spec_json)
    rig = load_rig(spec.rig)
    ms = rig.spec()
    _add_looks(ms, {rig.bone(f).body for f in rig.feet})
    _add_obstacles(ms, spec.environment)
    model = ms.compile()
    model.vis.headlight.ambient[:] = 0.42
    model.vis.headlight.diffuse[:] = 0.5
    model.vis.headlight.specular[:] = 0.1
    return model


def _add_looks(ms, feet: set[str]) -> None:
    """Sky, floor and limb colours (presentation only)."""
    import mujoco

    ms.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                   builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, rgb1=[0.99, 0.99, 1.0],
                   rgb2=[0.78, 0.83, 0.9], width=64, height=64)
    ms.add_texture(name="floor", type=mujoco.mjtTexture.mjTEXTURE_2D,
                   builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, rgb1=[0.9, 0.9, 0.88],
                   rgb2=[0.83, 0.84, 0.82], width=256, height=256,
                   mark=mujoco.mjtMark.mjMARK_EDGE, markrgb=[0.72, 0.73, 0.72])
    mat = ms.add_material(name="floor", texrepeat=[2, 2], texuniform=True)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "floor"
    for geom in ms.geoms:
        if geom.name == "ground":
            geom.material, geom.rgba = "floor", [1, 1, 1, 1]
    for body in ms.bodies:
        for geom in body.geoms:
            if body.name and body.name != "world":
                geom.rgba = limb_rgba(body.name, body.name in feet)


def _add_obstacles(ms, environment) -> None:
    """Boxes and meshes exactly as the simulation builds them."""
    from pipeline.motion import scene

    scene.add_obstacles(ms, environment)


def render_job(job: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Render every shot of a loaded job (see the module docstring)."""
    import mujoco

    models = [render_model(str(s)) for s in job["specs"]]
    datas = [mujoco.MjData(m) for m in models]
    renderers: dict[tuple[int, int, int], mujoco.Renderer] = {}
    out: dict[str, np.ndarray] = {}
    try:
        for i in range(int(job["n_shots"])):
            k = int(job[f"shot{i}_model"])
            w, h = (int(v) for v in job[f"shot{i}_size"])
            key = (k, w, h)
            if key not in renderers:
                renderers[key] = mujoco.Renderer(models[k], height=h, width=w)
            out[f"shot{i}"] = _render_shot(renderers[key], models[k], datas[k],
                                           job[f"shot{i}_qpos"], job[f"shot{i}_cam"])
    finally:
        for r in renderers.values():
            r.close()
    return out


def _render_shot(renderer, model, data, qpos: np.ndarray, cam_params: np.ndarray) -> np.ndarray:
    import mujoco

    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = cam_params[:3]
    cam.distance, cam.azimuth, cam.elevation = (float(v) for v in cam_params[3:6])
    frames = []
    for q in np.atleast_2d(qpos):
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera=cam)
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
            renderer.scene.flags[flag] = 0
        frames.append(renderer.render().copy())
    return np.array(frames, dtype=np.uint8)


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        sys.stderr.write("usage: python -m reports.render_worker JOB.npz OUT.npz\n")
        return 2
    with np.load(argv[0], allow_pickle=False) as z:
        job = {k: z[k] for k in z.files}
    out = render_job(job)
    out["backend"] = np.array(os.environ.get("MUJOCO_GL", ""))
    np.savez(argv[1], **out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
