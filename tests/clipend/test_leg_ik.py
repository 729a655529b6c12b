"""The leg IK's hip solve (``pipeline.clipend.leg_ik``): it only ever brings the ankle closer
to its target, so a far or unreachable target never swings the leg onto another branch."""

import numpy as np

# A pose of the end treatment's window on RobotExpressive Walking -> stand (the studio graph,
# strength 2x) with its left foot's target and heading: a full Gauss-Newton step from it,
# clipped at a hip limit, put the ankle 0.96 m from a target 0.14 m away
HELD_POSE = [0.031275, -0.061082, 0.815569, 0.998891, 0.029988, 0.034917, 0.009948, 0.13682,
             0.095518, -0.044551, 0.166708, -0.153875, -0.336705, -1.256216, 0.010911,
             -0.071292, 0.723491, 0.083676, 0.085345, 1.336864, -0.978584, -0.041444, 0.448967,
             0.984755, 0.140212, -0.050316, 0.799721, 0.488308, -0.083835, -0.100645,
             1.476753, 0.405963, 0.822116, 0.243226, 0.173051, 0.413462, -0.557676]
HELD_TARGET = [-0.278835, 0.057297, 0.250966]
HELD_FORWARD = [0.579405, 0.120164, -0.806133]


def _ankle_miss(solver, q, leg, target) -> float:
    return float(np.linalg.norm(solver.foot_frame(q, leg)[0] - target))


def _knee_only(solver, q, leg, target):
    """``q`` with only the knee set as the solve sets it first (its hip not yet moved)."""
    from pipeline.clipend.leg_ik import MAX_REACH, knee_angle

    out = np.array(q, float)
    solver.pose(out)
    hip = solver.data.xanchor[leg.hip_jnt[0]].copy()
    out[leg.knee_q] = knee_angle(np.linalg.norm(target - hip), leg.l1, leg.l2,
                                 *leg.knee_range, reach=MAX_REACH)
    return out, hip


def test_the_hip_solve_never_moves_the_ankle_away_from_its_target(solver, stand, crouch):
    rng = np.random.default_rng(7)
    for pose in (stand, crouch):
        for leg in solver.legs:
            for _ in range(40):
                q = np.array(pose, float)
                lo, hi = leg.hip_range[:, 0], leg.hip_range[:, 1]
                q[leg.hip_q] = rng.uniform(lo, hi)
                start, hip = _knee_only(solver, q, leg, np.zeros(3))
                target = hip + rng.normal(size=3) * 0.5
                start, _ = _knee_only(solver, q, leg, target)
                solved = solver.solve(q, leg, target)
                assert _ankle_miss(solver, solved, leg, target) <= \
                    _ankle_miss(solver, start, leg, target) + 1e-9


def test_a_foot_target_moving_smoothly_moves_the_foot_smoothly(solver, crouch):
    """Targets 1 cm apart along a line, each solved from the last solution: the ankle never
    jumps (a full Gauss-Newton step clipped at a hip limit swung it 0.8 m for a frame)."""
    leg = solver.legs[0]
    p0 = solver.foot_frame(crouch, leg)[0]
    q, last = np.array(crouch, float), p0
    for k in range(1, 60):
        target = p0 + np.array([0.01 * k, 0.004 * k, 0.002 * k])
        q = solver.solve(q, leg, target)
        now = solver.foot_frame(q, leg)[0]
        assert np.linalg.norm(now - last) < 0.05
        last = now


def test_a_held_foot_far_from_its_target_is_brought_closer_not_swung_away(solver):
    q, leg = np.array(HELD_POSE), solver.legs[0]
    target, forward = np.array(HELD_TARGET), np.array(HELD_FORWARD)
    before = _ankle_miss(solver, q, leg, target)
    after = _ankle_miss(solver, solver.solve(q, leg, target, forward), leg, target)
    assert after < before < 0.15


# A frame of the end window on crouch -> RobotExpressive Running (the studio graph): the
# joint-space correction has swung the right leg up (hip 2.0 rad), 0.53 m from its foot's
# target, where the local IK stops; the previous frame's solved leg is on the foot's path
SWUNG_POSE = [0.017089, -0.070102, 1.169940, 0.994133, -0.057693, 0.072558, 0.055735, 0.106551,
              0.032904, -0.008844, -0.041073, -0.040872, 0.022238, -0.860025, -1.144360,
              0.767301, 0.898870, 0.214435, 0.134965, 1.202161, -0.841805, 1.120123, -0.770891,
              1.218715, -0.106111, -0.192191, 1.344312, 1.997160, 0.094168, 0.061911, 1.414128,
              -0.191608, -0.550385, 0.262423, 0.561054, 1.430503, 0.460030]
PREVIOUS_FRAME = [-0.012474, -0.068584, 1.176024, 0.989657, -0.065381, 0.120417, 0.042465,
                  0.129852, 0.059825, -0.021611, 0.016400, -0.020070, 0.027360, -0.884120,
                  -1.032243, 0.753714, 0.886114, 0.236498, 0.141980, 1.198706, -0.876819,
                  1.099704, -0.669107, 1.184674, -0.079687, -0.193632, 1.317456, 0.889823,
                  0.094672, 0.174863, 0.269735, 0.069873, 0.391215, 0.166231, 0.549881,
                  1.120233, 0.373392]
SWUNG_TARGET = [-0.251338, -0.174889, 0.442722]
SWUNG_FORWARD = [0.233963, -0.297459, -0.925624]


def test_a_leg_swung_off_its_foots_path_is_solved_from_the_previous_frame(solver):
    from types import SimpleNamespace

    from pipeline.clipend.feet import solve_legs

    q, leg = np.array(SWUNG_POSE), solver.legs[1]
    target, forward = np.array(SWUNG_TARGET), np.array(SWUNG_FORWARD)
    path = SimpleNamespace(leg=leg)
    alone = solve_legs(solver, [path], q, [(target, forward)])
    warm = solve_legs(solver, [path], q, [(target, forward)], warm=np.array(PREVIOUS_FRAME))
    assert _ankle_miss(solver, alone, leg, target) > 0.3  # the local IK stops off the path
    assert _ankle_miss(solver, warm, leg, target) < 1e-4
    untouched = [i for i in range(len(q)) if i not in [*leg.hip_q, leg.knee_q, leg.ankle_q]]
    np.testing.assert_array_equal(warm[untouched], q[untouched])  # only that leg moves
