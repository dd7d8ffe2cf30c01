"""Shared fixtures: the robots every test module uses, loaded once per session.

Plain shared names (paths, documents, input samples) are in :mod:`tests.helpers`.
"""

import pytest

import rtdic
from tests.helpers import TWO_LINK_URDF


@pytest.fixture(scope="session")
def two_link_robot():
    """The paper's two-link arm on the x-y task, gravity along -y (eq. 52-54)."""
    return rtdic.Robot.from_urdf(TWO_LINK_URDF, "tip", ["x", "y"], gravity=[0, -9.8, 0])


@pytest.fixture(scope="session")
def panda_robot():
    """The Panda (7 joints, fingers locked) on a pose task: a redundant arm."""
    return rtdic.Robot.from_example("panda", task="pose")


@pytest.fixture(scope="session")
def ur5_robot():
    """The UR5 (6 joints) on a pose task: a square task Jacobian."""
    return rtdic.Robot.from_example("ur5", task="pose")
