"""The balance feedback layer (pipeline.motion.balance): its formula against hand-computed
values, determinism, batch independence, and that without gains nothing changes."""

import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from pipeline.errors import ConfigError
from pipeline.motion import ClipState, TransitionSpec, build_problem
from pipeline.motion.balance import BalanceGains, corrections, heading_pitch_roll
from pipeline.rig import load_rig

RIG = load_rig("humanoid30")
J = {n: i for i, n in enumerate(RIG.joint_names)}
FLEX = np.array([J["LeftUpperLeg_flex"], J["RightUpperLeg_flex"]])
ABD = np.array([J["LeftUpperLeg_abduct"], J["RightUpperLeg_abduct"]])
ANKLE = np.array([J["LeftFoot_flex"], J["RightFoot_flex"]])
G = BalanceGains(step_d=0.5, step_v=0.25, ankle_d=1.0, ankle_v=0.1, torso=2.0, limit=10.0)


def yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def xmat(quat) -> np.ndarray:
    """(1, 9) row-major rotation matrix of a quaternion (w, x, y, z), as MuJoCo's xmat."""
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(quat, float))
    return m[None]


def correct(touch, *, quat=None, com=(0.3, 0.1, 0.9), vel=(1.0, -0.2, 0.0), g=G,
            support=(0.0, 0.0)):
    feet = np.array([[[0.1, 0.1, 0.08], [-0.1, -0.1, 0.08]]])  # left, right ankles
    sup = np.array([support], dtype=float)
    q = xmat(yaw_quat(0.0) if quat is None else quat)
    c = corrections(g, np.array([com], float), np.array([vel], float), feet,
                    np.array([touch]), q, sup, FLEX, ABD, ANKLE, RIG.n_joints)
    return c[0], sup[0]


def test_single_support_on_the_right_places_the_left_foot_and_pushes_with_the_right_ankle():
    c, sup = correct([False, True])
    assert sup.tolist() == [-0.1, -0.1]  # the right ankle
    d_fwd, d_left, v_fwd, v_left = 0.3 + 0.1, 0.1 + 0.1, 1.0, -0.2
    assert c[FLEX[0]] == pytest.approx(0.5 * d_fwd + 0.25 * v_fwd)  # swing hip forward
    assert c[ABD[0]] == pytest.approx(+(0.5 * d_left + 0.25 * v_left))  # left leg outwards
    assert c[ANKLE[1]] == pytest.approx(1.0 * d_fwd + 0.1 * v_fwd)  # stance ankle plantarflexes
    assert c[FLEX[1]] == 0.0 and c[ABD[1]] == 0.0 and c[ANKLE[0]] == 0.0  # upright pelvis
    others = np.delete(c, [FLEX[0], ABD[0], ANKLE[1]])
    assert not others.any()


def test_single_support_on_the_left_moves_the_right_leg_with_the_opposite_abduction_sign():
    c, sup = correct([True, False])
    d_left, v_left = 0.1 - 0.1, -0.2
    assert sup.tolist() == [0.1, 0.1]
    assert c[ABD[1]] == pytest.approx(-(0.5 * d_left + 0.25 * v_left))
    assert c[FLEX[1]] == pytest.approx(0.5 * 0.2 + 0.25 * 1.0)


def test_double_support_uses_the_midpoint_and_both_ankles_no_swing():
    c, sup = correct([True, True])
    assert sup.tolist() == [0.0, 0.0]
    push = 1.0 * 0.3 + 0.1 * 1.0
    assert c[ANKLE].tolist() == pytest.approx([push, push])
    assert c[FLEX].tolist() == [0.0, 0.0] and c[ABD].tolist() == [0.0, 0.0]


def test_no_contact_keeps_the_last_support_and_corrects_nothing():
    c, sup = correct([False, False], support=(0.25, -0.5))
    assert sup.tolist() == [0.25, -0.5] and not c.any()


def test_offsets_are_taken_in_the_heading_frame():
    """Facing +Y (yaw 90 deg): world +Y is forward, world -X is left."""
    c, _ = correct([False, True], quat=yaw_quat(math.pi / 2), com=(-0.1, 0.4, 0.9),
                   vel=(0.0, 1.0, 0.0))
    d_fwd, v_fwd = 0.4 + 0.1, 1.0  # world y
    d_left = -(-0.1 + 0.1)  # minus world x
    assert c[FLEX[0]] == pytest.approx(0.5 * d_fwd + 0.25 * v_fwd)
    assert c[ABD[0]] == pytest.approx(0.5 * d_left)


def test_a_leaning_pelvis_is_righted_through_the_stance_hips():
    pitch, roll = 0.2, -0.1
    q = np.array([math.cos(pitch / 2), 0, math.sin(pitch / 2), 0])  # nose down
    _, _, p, _ = heading_pitch_roll(xmat(q))
    assert p[0] == pytest.approx(pitch)
    r = np.array([math.cos(roll / 2), math.sin(roll / 2), 0, 0])
    _, _, _, rr = heading_pitch_roll(xmat(r))
    assert rr[0] == pytest.approx(roll)
    cy, sy, _, _ = heading_pitch_roll(xmat(yaw_quat(0.7)))
    assert (cy[0], sy[0]) == pytest.approx((math.cos(0.7), math.sin(0.7)))
    c, _ = correct([True, True], quat=q, com=(0.0, 0.0, 0.9), vel=(0.0, 0.0, 0.0))
    assert c[FLEX].tolist() == pytest.approx([-2.0 * pitch, -2.0 * pitch])
    c, _ = correct([True, True], quat=r, com=(0.0, 0.0, 0.9), vel=(0.0, 0.0, 0.0))
    assert c[ABD].tolist() == pytest.approx([2.0 * roll, -2.0 * roll])


def test_corrections_are_clipped_to_the_limit():
    c, _ = correct([False, True], g=BalanceGains(step_d=100, step_v=0, ankle_d=0, ankle_v=0,
                                                 torso=0, limit=0.3))
    assert c[FLEX[0]] == 0.3 and c[ABD[0]] == 0.3


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf, True, "1"])
def test_gains_are_validated(bad):
    with pytest.raises(ConfigError) as info:
        BalanceGains(torso=bad)
    assert info.value.field == "balance.torso"


def walk_crouch(balance):
    return build_problem(TransitionSpec(source=ClipState("walk", 0.8),
                                        target=ClipState("crouch", 0.0), balance=balance))


@pytest.fixture(scope="module")
def with_layer():
    return walk_crouch(BalanceGains())


def sample_x(problem, n=6, seed=3):
    rng = np.random.default_rng(seed)
    ig = problem.initial_guess()
    return np.vstack([ig, np.clip(ig + 0.05 * rng.standard_normal((n - 1, problem.dim)), 0, 1)])


def test_zero_gains_change_nothing_and_the_layer_does(with_layer):
    off = walk_crouch(None)
    zero = walk_crouch(BalanceGains(step_d=0, step_v=0, ankle_d=0, ankle_v=0, torso=0))
    X = sample_x(off)
    f_off = [r.fitness for r in off.evaluate_batch(X)]
    assert [r.fitness for r in zero.evaluate_batch(X)] == f_off
    on = [r.fitness for r in with_layer.evaluate_batch(X)]
    assert on != f_off


def test_batch_composition_does_not_matter_with_the_layer(with_layer):
    X = sample_x(with_layer)
    together = [r.fitness for r in with_layer.evaluate_batch(X)]
    alone = [with_layer.evaluate(x).fitness for x in X[::-1]][::-1]
    pairs = [r.fitness for r in with_layer.evaluate_batch(np.vstack([X[3:], X[:3]]))]
    assert together == alone == pairs[3:] + pairs[:3]


PROBE = """
import numpy as np
from pipeline.motion import ClipState, TransitionSpec, build_problem
from pipeline.motion.balance import BalanceGains
p = build_problem(TransitionSpec(source=ClipState("walk", 0.8), target=ClipState("crouch", 0.0),
                                 balance=BalanceGains()))
rng = np.random.default_rng(3)
ig = p.initial_guess()
X = np.vstack([ig, np.clip(ig + 0.05 * rng.standard_normal((5, p.dim)), 0, 1)])
print(" ".join(float(r.fitness).hex() for r in p.evaluate_batch(X)))
"""


def test_same_x_same_fitness_in_another_process(with_layer):
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == [float(r.fitness).hex() for r in with_layer.evaluate_batch(sample_x(with_layer))]


def test_fade_weight_falls_linearly_to_zero_at_the_end_of_the_schedule():
    from pipeline.motion.balance import fade_weight

    w = fade_weight(np.array([1.0, 0.3, 0.15, 0.0, -0.01]), 0.3)
    assert w.tolist() == pytest.approx([1.0, 1.0, 0.5, 0.0, 0.0])


def test_a_faded_layer_changes_only_the_last_part_of_each_rollout():
    from pipeline.motion.guesses import CrossfadeGuess

    # the crossfade guess stays up (a body lying on the ground gets no corrections to fade)
    def problem(gains):
        return build_problem(TransitionSpec(source=ClipState("walk", 0.8),
                                            target=ClipState("crouch", 0.0), balance=gains,
                                            guess=CrossfadeGuess()))

    full_p, faded = problem(BalanceGains()), problem(BalanceGains(fade=0.25))
    X = sample_x(full_p, n=3)
    for full, fade in zip(full_p.simulate(X), faded.simulate(X)):
        early = full.times < full.times[-1] - 0.25 - 1e-9  # before the fade window starts
        assert np.array_equal(full.body_pos[early], fade.body_pos[early])
        assert not np.array_equal(full.body_pos[-1], fade.body_pos[-1])


def test_fade_off_keeps_the_spec_identity():
    from pipeline.jobs import spec_to_json

    spec = TransitionSpec(source=ClipState("walk", 0.8), target=ClipState("crouch", 0.0),
                          balance=BalanceGains())
    assert '"fade"' not in spec_to_json(spec)
    faded = TransitionSpec(source=ClipState("walk", 0.8), target=ClipState("crouch", 0.0),
                           balance=BalanceGains(fade=0.2))
    assert '"fade":0.2' in spec_to_json(faded)
