"""Where the root goal stands out of a moving source: along the source's motion, where it stops.

The root goal (eq. 8.5) puts the target's root at the source's root plus ``root_offset``
(forward, left; m, in the source's heading frame). At offset 0 out of a walk it asks the walker
to stop dead where it stands: walk@0.8 -> crouch scores mu_R 0.725 m^2 there, a root factor of
about 1e-4. ``stopping_offset`` places it where the body, braking from its root velocity v
(m/s, the source state's) at a constant deceleration over ``STOP_TIME`` s, comes to rest:
v * STOP_TIME / 2 along the motion. An in-place walk cycle (root within 0.06 m/s) keeps its goal
where it stands. Units: m, s.
"""

from __future__ import annotations

import numpy as np

from pipeline.clips import heading_of

STOP_TIME = 1.0  # s: the time a walker takes to stop (about two footsteps at 1.2 m/s)


def stopping_offset(qpos: np.ndarray, qvel: np.ndarray, *, stop_time: float = STOP_TIME
                    ) -> tuple[float, float]:
    """(forward, left) m in the heading frame of a state (qpos (7 + J,), qvel (6 + J,)):
    where its root comes to rest braking uniformly from its horizontal velocity over
    ``stop_time`` s."""
    heading = heading_of(qpos)
    c, s = np.cos(heading), np.sin(heading)
    vx, vy = float(qvel[0]), float(qvel[1])
    d = 0.5 * stop_time
    return (float(d * (c * vx + s * vy)), float(d * (-s * vx + c * vy)))
