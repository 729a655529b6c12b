"""Shared fixtures: the quickstart stand -> crouch problem, built once per test session."""

import pytest

from pipeline.motion import ClipState, TransitionSpec, build_problem


@pytest.fixture(scope="session")
def stand_crouch():
    return build_problem(TransitionSpec(source=ClipState("stand", 1.0),
                                        target=ClipState("crouch", 0.0)))
