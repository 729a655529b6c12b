"""Trajectory parameters: the unit box map, the C1 spline over the knots, the initial guess."""

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from pipeline.motion.params import (MAX_DURATION, Controls, ParameterSpace, control_curve, knots,
                                    pchip)
from pipeline.rig import load_rig


@pytest.fixture(scope="module")
def space():
    rig = load_rig("humanoid30")
    return ParameterSpace(5, rig.joint_range, 3, rig.torque_max)


def test_dimension_is_34_per_control_point(space):
    assert space.dim == 170


def test_encode_decode_round_trip(space):
    x = np.random.default_rng(0).random(space.dim)
    assert np.allclose(space.encode(space.decode(x)), x)


def test_decoded_values_are_in_their_ranges(space):
    c = space.decode(np.ones(space.dim))
    assert np.all(c.durations == MAX_DURATION)
    assert np.allclose(c.targets, space.hi) and np.allclose(c.limits, 100.0)


def _curve(space, x, start):
    t, v = knots(space.decode(x), start)
    at = np.linspace(0.0, t[-1], 2001)
    return t, v, at, control_curve(t, v, at)


def test_spline_passes_through_its_knots(space):
    rng = np.random.default_rng(1)
    x = rng.random(space.dim)
    start = (space.lo + space.hi) / 2
    t, v = knots(space.decode(x), start)
    assert np.allclose(control_curve(t, v, t), v, atol=1e-12)


def test_spline_is_c1_at_interior_knots(space):
    rng = np.random.default_rng(2)
    x = rng.random(space.dim)
    t, v = knots(space.decode(x), (space.lo + space.hi) / 2)
    h = 1e-7
    for tk in t[1:-1]:
        left = (control_curve(t, v, np.array([tk])) - control_curve(t, v, np.array([tk - h]))) / h
        right = (control_curve(t, v, np.array([tk + h])) - control_curve(t, v, np.array([tk]))) / h
        assert np.allclose(left, right, rtol=1e-3, atol=1e-3)


def test_zero_durations_drop_points(space):
    x = np.random.default_rng(3).random(space.dim).reshape(5, 34)
    x[1, 0] = 0.0  # control point 2 at the same time as point 1
    x[4, 0] = 0.0
    t, v = knots(space.decode(x.ravel()), (space.lo + space.hi) / 2)
    assert len(t) == 4 and np.all(np.diff(t) > 0)
    at = np.linspace(0, t[-1], 500)
    assert np.all(np.isfinite(control_curve(t, v, at)))


def test_all_zero_durations_give_a_constant_start_pose(space):
    start = (space.lo + space.hi) / 2
    t, v = knots(space.decode(np.zeros(space.dim)), start)
    assert len(t) == 1
    out = control_curve(t, v, np.zeros(3))
    assert np.allclose(out[:, :30], start)


def test_values_stay_inside_joint_and_torque_limits(space):
    rng = np.random.default_rng(4)
    for _ in range(200):
        x = rng.random(space.dim)
        x[rng.random(space.dim) < 0.1] = rng.choice([0.0, 1.0])
        start = space.lo + rng.random(30) * (space.hi - space.lo)
        _, _, _, out = _curve(space, x, start)
        assert np.all(out[:, :30] >= space.lo - 1e-12) and np.all(out[:, :30] <= space.hi + 1e-12)
        assert np.all(out[:, 30:] >= -1e-12) and np.all(out[:, 30:] <= 100.0 + 1e-12)


def test_numpy_pchip_equals_scipy():
    rng = np.random.default_rng(5)
    for _ in range(50):
        n = int(rng.integers(3, 7))
        t = np.concatenate([[0.0], np.cumsum(rng.random(n - 1) * 0.5 + 1e-3)])
        v = rng.random((n, 33))
        v[rng.random((n, 33)) < 0.2] = 0.5  # flat pieces exercise the zero-slope branches
        at = np.linspace(0, t[-1], 100)
        assert np.allclose(pchip(t, v, at), PchipInterpolator(t, v, axis=0)(at), atol=1e-12)


def test_initial_guess_is_the_thesis_guess(space):
    start, end = space.lo * 0.2 + space.hi * 0.8, space.lo * 0.6 + space.hi * 0.4
    v0, v1 = np.full(30, 0.5), np.full(30, -0.3)
    c = space.decode(space.initial_guess(start, v0, end, v1))
    assert np.allclose(c.durations, 0.25)
    assert np.allclose(c.limits, 50.0)
    assert np.allclose(c.targets[-1], end)
    expect_second = np.clip(start + v0 * 0.1, space.lo, space.hi)
    assert np.allclose(c.targets[0], expect_second)
    assert np.allclose(c.targets[3], np.clip(end - v1 * 0.1, space.lo, space.hi))
    assert np.allclose(c.targets[1], np.clip(start + 2 / 5 * (end - start), space.lo, space.hi))
