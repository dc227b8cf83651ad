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


@pytest.fixture(scope="session")
def paper_cases():
    """The seed's two cases, simulated once for the whole test session (they take a few seconds)."""
    from mobman.scenarios import PAPER_CASES, run_paper_case

    return {case.name: run_paper_case(case) for case in PAPER_CASES}
