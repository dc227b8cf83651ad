import numpy as np
import pytest

import mobman.robots as robots


@pytest.fixture(scope="session")
def paper_robot():
    return robots.paper_robot()


@pytest.fixture(scope="session")
def tiago():
    return robots.tiago()


@pytest.fixture(scope="session")
def panda_on_platform():
    return robots.panda_on_platform()


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


def random_coords(robot, rng):
    """Random minimal coordinates: platform anywhere, every joint in [-pi, pi]."""
    z = rng.uniform(-np.pi, np.pi, robot.nv)
    z[:2] = rng.uniform(-5.0, 5.0, 2)
    return z
