"""The transition problem: determinism, robustness, calibration, physics sanity, bad input."""

import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from pipeline.errors import ConfigError, PipelineError, RigError
from pipeline.motion import ClipState, Sigmas, TransitionSpec, build_problem

PROBE = """
import numpy as np
from pipeline.motion import ClipState, TransitionSpec, build_problem
p = build_problem(TransitionSpec(source=ClipState("stand", 1.0), target=ClipState("crouch", 0.0)))
X = np.vstack([p.initial_guess(), np.random.default_rng(7).random((3, p.dim))])
print(" ".join(float(r.fitness).hex() for r in p.evaluate_batch(X)))
"""


def test_same_x_is_bit_identical_in_two_processes(stand_crouch):
    outs = [subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                           check=True).stdout.split() for _ in range(2)]
    X = np.vstack([stand_crouch.initial_guess(), np.random.default_rng(7).random((3, 170))])
    here = [float(r.fitness).hex() for r in stand_crouch.evaluate_batch(X)]
    assert outs[0] == outs[1] == here


def test_result_does_not_depend_on_batch_composition(stand_crouch):
    rng = np.random.default_rng(11)
    X = rng.random((6, stand_crouch.dim))
    together = [r.fitness for r in stand_crouch.evaluate_batch(X)]
    alone = [stand_crouch.evaluate(x).fitness for x in X[::-1]][::-1]
    assert together == alone


def test_random_and_extreme_x_never_raise_and_stay_in_unit_interval():
    problem = build_problem(TransitionSpec(source=ClipState("stand", 1.0),
                                           target=ClipState("crouch", 0.0), control_points=3))
    rng = np.random.default_rng(0)
    D = problem.dim
    extremes = [np.zeros(D), np.ones(D), np.arange(D) % 2.0, 1.0 - np.arange(D) % 2.0,
                np.full(D, 0.5)]
    X = np.vstack([np.array(extremes), rng.random((2000 - len(extremes), D))])
    fit = np.array([r.fitness for r in problem.evaluate_batch(X)])
    assert fit.shape == (2000,)
    assert np.all(np.isfinite(fit)) and np.all((fit >= 0.0) & (fit <= 1.0))


def test_extremes_at_full_size(stand_crouch):
    D = stand_crouch.dim
    X = np.array([np.zeros(D), np.ones(D), np.arange(D) % 2.0, 1.0 - np.arange(D) % 2.0])
    for r in stand_crouch.evaluate_batch(X):
        assert math.isfinite(r.fitness) and 0.0 <= r.fitness <= 1.0


def test_x_outside_the_box_is_an_invalid_sample_not_a_crash(stand_crouch):
    x = stand_crouch.initial_guess()
    x[3] = 1.5
    r = stand_crouch.evaluate(x)
    assert r.fitness == 0.0 and r.status == "invalid"


def test_jerk_goal_spans_the_thesis_sweep(stand_crouch):
    """sJ = 200 barely matters, sJ = 20 dominates, on the initial guess (JERK_UNIT = m/s^3)."""
    for s_j, check in ((200.0, lambda f: f > 0.9), (20.0, lambda f: f < 0.5)):
        r = stand_crouch.with_sigmas(Sigmas(J=s_j)).evaluate(stand_crouch.initial_guess())
        assert check(math.exp(-0.5 * r.mu_J / s_j ** 2)), (s_j, r.mu_J)


def test_initial_guess_keeps_the_character_on_its_feet(stand_crouch):
    """Only the feet touch the ground and nothing sinks into it by more than 1 cm."""
    p = stand_crouch
    core = p._core
    model, data = core.model, mujoco.MjData(core.model)
    sched = p.schedule(p.initial_guess())
    feet = {model.body(f).id for f in p.rig.feet}
    saved = model.actuator_forcerange.copy()
    mujoco.mj_resetData(model, data)
    data.qpos[:], data.qvel[:] = core.start.qpos, core.start.qvel
    deepest, touched = 0.0, set()
    try:
        for s in range(sched.n_steps):
            data.ctrl[:] = sched.targets[s]
            model.actuator_forcerange[:, 0], model.actuator_forcerange[:, 1] = \
                -sched.limits[s], sched.limits[s]
            mujoco.mj_step(model, data)
            for c in data.contact[: data.ncon]:
                for g in c.geom:
                    body = int(model.geom_bodyid[g])
                    if body:
                        touched.add(body)
                deepest = min(deepest, float(c.dist))
    finally:
        model.actuator_forcerange[:] = saved
    assert touched <= feet, [model.body(b).name for b in touched - feet]
    assert deepest > -0.01


def test_result_parts_are_reported(stand_crouch):
    r = stand_crouch.evaluate(stand_crouch.initial_guess())
    assert r.ok and 0 < r.fitness < 1 and r.i_max > 0
    assert r.t_max == pytest.approx(r.i_max * stand_crouch.frame_dt)
    expect = r.f_E * math.exp(-0.5 * (r.mu_J / 100.0 ** 2 + r.mu_D / 1.0))
    assert r.fitness == pytest.approx(expect)


@pytest.mark.parametrize("make, field", [
    (lambda: Sigmas(P=0.0), "sigma.P"),
    (lambda: Sigmas(J=-1.0), "sigma.J"),
    (lambda: TransitionSpec(source=ClipState("stand"), target=ClipState("crouch"),
                            control_points=0), "control_points"),
    (lambda: build_problem(TransitionSpec(source=ClipState("stand", 99.0),
                                          target=ClipState("crouch"))), "from.at"),
    (lambda: build_problem(TransitionSpec(source=ClipState("stand", 1.0),
                                          target=ClipState("crouch"), rig="humanoid31")), "rig"),
])
def test_bad_input_names_the_field(make, field):
    with pytest.raises(ValueError) as info:
        make()
    assert isinstance(info.value, PipelineError) and isinstance(info.value, ConfigError)
    assert info.value.field == field and field in str(info.value)


def test_unknown_rig_suggests_the_nearest():
    with pytest.raises(RigError, match="humanoid30"):
        build_problem(TransitionSpec(source=ClipState("stand", 1.0), target=ClipState("crouch"),
                                     rig="humanoid31"))


def test_transition_clip_ends_on_the_goal_pose(stand_crouch):
    from pipeline.clips import heading_of
    from pipeline.clipend.clip import transition_clip

    x = stand_crouch.initial_guess()
    goal = stand_crouch.goal.state.qpos
    strict = transition_clip(stand_crouch, x, fps=30, anchor="goal")
    assert np.array_equal(strict.qpos[-1], goal)
    achieved = transition_clip(stand_crouch, x, fps=30, end="inertialize")
    rollout = stand_crouch.simulate(x[None])[0]
    cut = rollout.qpos[stand_crouch.score(rollout).i_max]
    assert np.array_equal(achieved.qpos[-1, 2:], goal[2:])
    assert np.array_equal(achieved.qpos[-1, :2], cut[:2])
    assert heading_of(achieved.qpos[-1]) == pytest.approx(heading_of(goal))
    assert achieved.qpos[0] == pytest.approx(stand_crouch.start.qpos)
    # the planted end keeps the literal goal placement when asked for it
    assert np.array_equal(transition_clip(stand_crouch, x, fps=30, anchor="goal",
                                          end="planted").qpos[-1], goal)


def test_evaluate_command_prints_the_same_text_twice(capsys):
    from pipeline.cli import main

    outs = []
    for _ in range(2):
        assert main(["evaluate", "--from", "stand", "--to", "crouch"]) == 0
        outs.append(capsys.readouterr().out)
    assert outs[0] == outs[1] and "initial guess fitness f = " in outs[0]
    assert "mu_J" in outs[0] and "mu_D" in outs[0]


def test_a_start_pose_below_the_ground_is_raised_onto_it():
    """RobotExpressive's Walking at 0.5 s sunk 7.5 mm (as the file has it before the import's
    ground lift): the simulation starts on the ground (only the root height changes); stand is
    left as it is."""
    from pipeline.clipend.leg_ik import solver_for
    from pipeline.clips import Kinematics, load_clip, state_at
    from pipeline.motion.problem import GROUND_TOLERANCE, _above_ground
    from pipeline.motion.scene import build_model
    from pipeline.paths import project_root
    from pipeline.rig import load_rig

    kin = Kinematics(load_rig("humanoid30"), build_model("humanoid30"))
    solver = solver_for("humanoid30")
    clip = load_clip(str(project_root() / "examples/clips/RobotExpressive.glb#Walking"),
                     rig="humanoid30")
    s = state_at(clip, 0.5, kin)
    assert abs(solver.lowest_point(s.qpos)) < 1e-4  # the import lifted it onto the ground
    s = s.transformed(0.0, np.array([0.0, 0.0, -0.0075]), s.qpos[:3])
    assert solver.lowest_point(s.qpos) < -0.005
    up = _above_ground(s, "humanoid30")
    assert abs(solver.lowest_point(up.qpos)) < 1e-9
    assert np.array_equal(up.qpos[3:], s.qpos[3:]) and np.array_equal(up.qvel, s.qvel)
    np.testing.assert_allclose(up.body_pos[:, 2] - s.body_pos[:, 2], up.qpos[2] - s.qpos[2])
    stand = state_at(load_clip("stand", rig="humanoid30"), 1.0, kin)
    assert _above_ground(stand, "humanoid30") is stand
    assert GROUND_TOLERANCE <= 0.001
