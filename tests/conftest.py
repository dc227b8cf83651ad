import os

import numpy as np
import pinocchio as pin
import pytest

import mobman.description.robots as robots
from mobman.control.rows.base import Bounds, Level


@pytest.hookimpl(wrapper=True)
def pytest_make_collect_report(collector):
    """With ``MOBMAN_REQUIRE_BROWSER=1`` (CI), a browser test module that skips itself (no Chromium or
    Playwright) is a collection error instead of a skip."""
    report = yield
    if report.skipped and isinstance(collector, pytest.Module) and "browser" in collector.path.name:
        if os.environ.get("MOBMAN_REQUIRE_BROWSER") == "1":
            reason = report.longrepr[-1] if isinstance(report.longrepr, tuple) else report.longrepr
            report.outcome = "failed"
            report.longrepr = f"MOBMAN_REQUIRE_BROWSER=1, but {collector.nodeid} skips: {reason}"
    return report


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


def state_within_limits(robot, rng, k, velocity, lower, upper):
    """(coords, nu) of a random state whose arm joints with both limits are inside them (every third ``k`` away from
    the ends by 5 % of the range) and whose rates are up to (k % 3) / 4 of the velocity limits (1 where there is none).
    """
    coords = random_coords(robot, rng)
    arm = np.asarray(robot.arm_v_indices)
    inside = np.isfinite(lower[2:]) & np.isfinite(upper[2:])
    near = rng.uniform(0.05, 0.95, robot.n_arm) if k % 3 == 0 else rng.uniform(0.0, 1.0, robot.n_arm)
    coords[arm[inside]] = (lower[2:] + near * (upper[2:] - lower[2:]))[inside]
    nu = rng.uniform(-1.0, 1.0, robot.n_nu) * np.where(np.isfinite(velocity), velocity, 1.0) * (k % 3) / 4
    return coords, nu


def obstacles_near(xy, rng, cylinder_spread_m=0.5, box_spread_m=0.2):
    """A cylinder (r 0.1 m, 0.4 m high) and a 0.5 x 0.3 m box (0.3 m high, any yaw) placed at random within the spreads
    [m] of the floor point ``xy``: a world whose pairs come near a hand there."""
    from mobman.description.obstacles import BoxObstacle, CylinderObstacle

    return (
        CylinderObstacle(tuple(xy + rng.uniform(-cylinder_spread_m, cylinder_spread_m, 2)), 0.1, 0.4),
        BoxObstacle(tuple(xy + rng.uniform(-box_spread_m, box_spread_m, 2)), (0.5, 0.3), 0.3,
                    yaw_rad=rng.uniform(-3, 3)),
    )  # fmt: skip


def matrix_with_singular_values(rng, m, n, smallest=None):
    """A random (m, n) matrix and its singular values (descending), the smallest set to ``smallest``."""
    u, s, vt = np.linalg.svd(rng.normal(size=(m, n)), full_matrices=False)
    if smallest is not None:
        s[-1] = smallest
    return (u * s) @ vt, s


@pytest.fixture(scope="session")
def paper_record():
    """The record (a :class:`mobman.sim.record.RunInfo`) of a 10 ms paper-mode run, to vary with
    ``dataclasses.replace``."""
    from mobman.studies.scenarios import run_named

    return run_named("paper", "line", "paper", duration_s=0.01).info


@pytest.fixture(scope="session")
def full_record():
    """The record of a 10 ms full-mode run of the paper robot (Python backend)."""
    from mobman.studies.scenarios import run_named

    return run_named("paper", "line", "full", duration_s=0.01, backend="python").info


@pytest.fixture(scope="session")
def paper_cases():
    """The seed's two cases, simulated once for the whole test session (they take a few seconds)."""
    from mobman.studies.scenarios import PAPER_CASES, run_paper_case

    return {case.name: run_paper_case(case) for case in PAPER_CASES}


def drive_curve(robot, duration_s: float = 10.0, rate_hz: float = 1000.0):
    """Times (N,), q (N, nq) and the end-effector positions (N, 3) of the robot driving a curve."""
    t = np.linspace(0.0, duration_s, int(round(duration_s * rate_hz)) + 1)
    q = np.empty((t.size, robot.nq))
    for i, ti in enumerate(t):
        z = robot.neutral_coordinates(x=0.5 * ti, y=0.02 * ti**2, heading=0.2 * ti)
        z[robot.wheel_v_indices] = (3.1 * ti, 3.5 * ti)
        z[robot.arm_v_indices] = 0.4 * np.sin(0.5 * ti + np.arange(robot.n_arm))
        q[i] = robot.configuration(z)
    model, data = robot.model, robot.model.createData()
    ee = np.empty((t.size, 3))
    for i, qi in enumerate(q):
        pin.framesForwardKinematics(model, data, qi)
        ee[i] = data.oMf[robot.end_effector_frame_id].translation
    return t, q, ee


class GivenRows:
    """Rows ``matrix @ u >= lower`` given once (ClearanceRows), as the clearance rows enter the QP: they give way
    last and the law counts how many bind."""

    name = "given"
    level = Level.SOFT_LAST
    counts_binding = True

    def __init__(self, rows):
        self.rows = rows

    def bounds(self, state):
        lower = self.rows.lower
        return Bounds(self.rows.matrix @ state.u_star, lower, np.full(len(lower), np.inf))

    def matrix(self, state):
        return self.rows.matrix


def load_native_or_skip(extension=None, what="native kernels"):
    """The loaded compiled module (the kernels by default), or a skip of the test module; with MOBMAN_REQUIRE_NATIVE=1
    it is built if needed and fails instead of skipping."""
    from mobman.backends.native import library
    from mobman.errors import BuildError

    required = os.environ.get("MOBMAN_REQUIRE_NATIVE") == "1"
    try:
        return library.load(build_if_missing=required, extension=library.KERNELS if extension is None else extension)
    except BuildError as exc:
        if required:
            raise
        pytest.skip(f"{what} not available: {exc}")
