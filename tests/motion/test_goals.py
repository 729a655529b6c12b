"""Every formula of docs/design.md#goals against values computed by hand on small fixtures."""

import math

import numpy as np
import pytest

from pipeline.motion import goals
from pipeline.motion.spec import Sigmas


def test_pose_error_weights_bodies_by_importance():
    rel = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]]])  # (F=1, B=3, 3)
    goal = np.zeros((3, 3))
    k = np.array([1.0, 2.0, 1.0])
    # (1*0 + 2*1 + 1*4) / 4 = 1.5
    assert goals.pose_error(rel, goal, k) == pytest.approx([1.5])


def test_root_error_is_squared_distance():
    root = np.array([[1.0, 2.0, 2.0], [0.0, 0.0, 0.0]])
    assert goals.root_error(root, np.zeros(3)) == pytest.approx([9.0, 0.0])


def test_velocity_error_is_pose_error_on_velocities():
    vel = np.array([[[3.0, 4.0, 0.0], [0.0, 0.0, 1.0]]])
    goal = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    k = np.array([2.0, 2.0])
    assert goals.velocity_error(vel, goal, k) == pytest.approx([(2 * 25 + 2 * 1) / 4])


def test_pose_fitness_formula_and_goal_switched_off():
    f = goals.pose_fitness(np.array([0.04]), np.array([0.09]), np.array([0.16]), 0.2, 0.3, 0.4)
    assert f == pytest.approx([math.exp(-0.5 * (1 + 1 + 1))])
    off = goals.pose_fitness(np.array([0.04]), np.array([123.0]), np.array([0.0]), 0.2, math.inf,
                             1.0)
    assert off == pytest.approx([math.exp(-0.5)])


def test_cut_index_is_first_argmax():
    assert goals.cut_index(np.array([0.1, 0.5, 0.3, 0.5])) == 1


def test_cut_index_from_a_first_frame():
    f_e = np.array([0.9, 0.2, 0.5, 0.5, 0.1])
    assert goals.cut_index(f_e, 0) == 0
    assert goals.cut_index(f_e, 1) == 2  # first of the ties after frame 1
    assert goals.cut_index(f_e, 4) == 4


def test_first_cut_frame_at_or_after_min_duration():
    times = np.arange(40) * (4 / 240)  # the 60 Hz goal frames
    assert goals.first_cut_frame(times, 0.0) == 0
    assert goals.first_cut_frame(times, 0.3) == 18
    assert times[23] < 23 / 60  # a frame time a rounding below its nominal time still counts
    assert goals.first_cut_frame(times, 23 / 60) == 23
    assert goals.first_cut_frame(times, 0.31) == 19
    assert goals.first_cut_frame(times, 1.0) == 40  # no frame late enough


def test_jerk_on_uniform_frames_is_second_difference():
    # one body, velocity v(t) = t^2 -> dv/dt = 2t, d2v/dt2 = 2 exactly
    t = np.arange(5) * 0.1
    vel = np.zeros((5, 1, 3))
    vel[:, 0, 0] = t ** 2
    assert goals.jerk_error(vel, t) == pytest.approx(4.0)


def test_jerk_with_uneven_boundary_spacing_is_exact_for_quadratics():
    t = np.array([-0.1, 0.0, 1 / 60, 2 / 60, 2 / 60 + 0.1])
    vel = np.zeros((5, 2, 3))
    vel[:, 0, 2] = 3 * t ** 2  # jerk 6 on body 0, 0 on body 1
    # mean over 3 interior frames and 2 bodies of |jerk|^2: (36 + 0) / 2
    assert goals.jerk_error(vel, t) == pytest.approx(18.0)


def test_jerk_of_constant_velocity_is_zero():
    t = np.array([-0.1, 0.0, 0.1, 0.2])
    vel = np.ones((4, 3, 3))
    assert goals.jerk_error(vel, t) == 0.0


def test_collision_error_counts_each_vital_part_once():
    head = np.array([False, True, True])
    chest = np.array([False, False, False])
    assert goals.collision_error(head, chest, 1.0, 2.0) == 1.0
    assert goals.collision_error(head, ~chest, 1.0, 2.0) == 3.0
    assert goals.collision_error(~head & False, chest, 1.0, 2.0) == 0.0


def test_total_fitness_formula():
    s = Sigmas(J=10.0, D=1.0)
    f = goals.total_fitness(0.5, 100.0, 1.0, s.J, s.D)
    assert f == pytest.approx(0.5 * math.exp(-0.5 * (1.0 + 1.0)))
