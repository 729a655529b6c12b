"""pipeline.motion.root_goal: the root goal out of motion sits where the body stops."""

import numpy as np
import pytest

from pipeline.motion.root_goal import stopping_offset


def _state(heading_deg: float, vx: float, vy: float):
    h = np.radians(heading_deg)
    qpos = np.zeros(37)
    qpos[3:7] = [np.cos(h / 2), 0.0, 0.0, np.sin(h / 2)]
    qvel = np.zeros(36)
    qvel[:2] = vx, vy
    return qpos, qvel


def test_a_walker_stops_half_its_speed_times_the_stopping_time_ahead():
    assert stopping_offset(*_state(0.0, 1.2, 0.0), stop_time=1.0) == pytest.approx((0.6, 0.0))
    # the offset is in the heading frame: facing +Y, moving +Y is forward; moving -X is left
    assert stopping_offset(*_state(90.0, 0.0, 1.2), stop_time=1.0) == pytest.approx((0.6, 0.0))
    assert stopping_offset(*_state(90.0, -1.0, 0.0), stop_time=1.0) == pytest.approx((0.0, 0.5))


def test_a_body_at_rest_keeps_its_goal_where_it_stands():
    assert stopping_offset(*_state(30.0, 0.0, 0.0)) == (0.0, 0.0)
