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
