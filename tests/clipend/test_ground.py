"""pipeline.clipend.ground: the planted end's clip never goes below the ground."""

from __future__ import annotations

import numpy as np

from pipeline.clipend.curves import end_taper
from pipeline.clipend.ground import (
    LIFT_SMOOTHING, floors, lift_above_ground, lift_weight, raise_window,
)


def _sinking(solver, stand, depth: float, n: int = 31) -> np.ndarray:
    """A hand-made clip of a standing pose whose middle frames (a landing) sink ``depth`` m
    below where the pose stands on the floor (a smooth dip)."""
    q = np.repeat(stand[None], n, axis=0).astype(float)
    q[:, 2] -= solver.lowest_point(stand)  # the pose's lowest point exactly on the floor
    q[:, 2] -= depth * np.sin(np.linspace(0, np.pi, n)) ** 8
    return q


def test_no_interior_frame_is_left_below_the_ground(solver, stand):
    frames = _sinking(solver, stand, 0.013)
    assert min(solver.lowest_point(q) for q in frames) < -0.012
    out = lift_above_ground(solver, frames)
    lows = np.array([solver.lowest_point(q) for q in out])
    assert lows[LIFT_SMOOTHING:-LIFT_SMOOTHING].min() >= -1e-9  # raises never made smaller
    assert lows.min() > -0.005
    np.testing.assert_array_equal(out[[0, -1]], frames[[0, -1]])  # source and goal poses kept
    np.testing.assert_array_equal(out[:, [0, 1]], frames[:, [0, 1]])  # only heights change
    np.testing.assert_array_equal(out[:, 3:], frames[:, 3:])


def test_the_lift_is_smooth(solver, stand):
    out = lift_above_ground(solver, frames := _sinking(solver, stand, 0.013))
    lift = out[:, 2] - frames[:, 2]
    # no step between neighbouring frames larger than a smooth 13 mm bump allows
    assert np.abs(np.diff(lift)).max() < 0.005
    assert np.abs(np.diff(lift, n=2)).max() < 0.003


def test_a_clip_above_the_ground_is_unchanged(solver, stand):
    frames = _sinking(solver, stand, -0.01)  # a hop: everything above the floor
    assert lift_above_ground(solver, frames) is frames


def test_a_landing_right_after_the_first_frame_is_lifted(solver, stand):
    # the simulation's first landing: frames 1-3 sink 8 mm (out of a walk or a run)
    frames = np.repeat(stand[None], 20, axis=0).astype(float)
    frames[:, 2] -= solver.lowest_point(stand)
    frames[1:4, 2] -= 0.008
    out = lift_above_ground(solver, frames)
    assert min(solver.lowest_point(q) for q in out) > -1e-6
    np.testing.assert_array_equal(out[0], frames[0])


def test_lift_weight_fades_in_after_the_first_frame_and_out_before_the_last():
    w = lift_weight(21, start=1, end=5)
    assert w[0] == 0.0 and w[1] == 1.0 and w[-1] == 0.0
    assert np.all(np.diff(w[-6:]) <= 0) and 0 < w[-2] < 1
    np.testing.assert_allclose(lift_weight(21, start=5, end=5), end_taper(21, 5))


def test_end_taper():
    w = end_taper(21, 5)
    assert w[0] == 0.0 and w[-1] == 0.0 and np.all(w[5:16] == 1.0)
    assert np.all(np.diff(w[:6]) >= 0) and np.all(w >= 0) and np.all(w <= 1)
    assert end_taper(3, 5).tolist() == [0.0, 1.0, 0.0]


def test_last_guard_pass_raises_what_is_below_the_ground(solver, stand):
    sim = np.tile(stand, (9, 1))
    out = sim.copy()
    out[3:6, 2] -= np.array([0.02, 0.05, 0.03])  # three frames sunk into the ground
    frames = np.arange(1, 8)
    raise_window(solver, floors(solver, sim), out, frames)
    for k in range(9):
        assert solver.lowest_point(out[k]) >= min(0.0, solver.lowest_point(sim[k])) - 1e-9
    np.testing.assert_array_equal(out[[0, 8]], sim[[0, 8]])  # outside the frames: untouched
    before = out.copy()
    raise_window(solver, floors(solver, sim), out, frames)  # nothing left to raise: no change
    np.testing.assert_array_equal(out, before)
