"""Shared fixtures of the clip-end tests: the rig's leg solver and two of its poses."""

import pytest

from pipeline.clipend.leg_ik import solver_for
from pipeline.clips import load_clip

RIG = "humanoid30"


@pytest.fixture(scope="session")
def solver():
    return solver_for(RIG)


@pytest.fixture(scope="session")
def stand():
    """The stand clip's pose at 1 s (7 + J,)."""
    return load_clip("stand", rig=RIG).sample(1.0)


@pytest.fixture(scope="session")
def crouch():
    """The crouch clip's pose at 0 s (7 + J,)."""
    return load_clip("crouch", rig=RIG).sample(0.0)
