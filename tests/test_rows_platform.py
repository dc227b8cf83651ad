"""Platform rows (mobman.control.rows.platform) against P0's motion computed from the platform's twist.

P0 is the axle midpoint ``robot.drive.axle_midpoint_m``. Its forward speed and the yaw rate are computed two ways
that share nothing with the rows' G-based coefficients: from the twist v = S nu (Pinocchio's root velocity in the
platform frame, forward v_x and yaw omega: v_P0 = v_x - omega p0_y, and the same of S u for the accelerations),
and from Pinocchio's own kinematics of a frame added at P0 (its LOCAL velocity and classical acceleration; P0 has
no lateral velocity, so the classical forward acceleration is the rate of the forward speed). Robots: the paper
robot, TIAGo, and the paper robot with its axle moved to P0 = (-0.2, 0.1) m, so that the p0_y term counts.

* The rows' values at (nu, u) are P0's forward acceleration and the yaw acceleration; with u on a speed row's
  bound, v_P0 + a dt = +-v_max, on an acceleration row's bound a = +-a_max.
* Tolerances: the rows and the kinematics are a few products and sums of O(1) numbers, so they agree to rounding,
  64 eps times the size of the terms (observed: below 4 eps); on a speed bound a ~ v_max / dt, whose rounding
  times dt is a few eps of v_max.
* No limit given: no row; the rows are zero on the arm.
"""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from mobman.control.constrained import limit_rows
from mobman.control.rows.base import Level, RowState
from mobman.control.rows.platform import PlatformRows
from mobman.core.constraints import RollingConstraints
from mobman.description.limits import PlatformLimits, urdf_limits
from mobman.description.loader import load_urdf
from mobman.description.robots import PAPER_ROBOT_URDF, urdf_directory

EPS = np.finfo(float).eps
DT = 2e-3
LIMITS = PlatformLimits(
    linear_speed_m_s=0.8, angular_speed_rad_s=0.6, linear_acceleration_m_s2=1.5, angular_acceleration_rad_s2=2.0
)


@pytest.fixture(scope="module")
def offset_robot():
    """The paper robot with both wheels moved by (-0.2, 0.1) m: P0 off the root's x axis."""
    xml = (urdf_directory() / PAPER_ROBOT_URDF).read_text(encoding="utf-8")
    for old, new in (('origin xyz="0 -0.75 0.15"', 'origin xyz="-0.2 -0.65 0.15"'),
                     ('origin xyz="0 0.75 0.15"', 'origin xyz="-0.2 0.85 0.15"')):  # fmt: skip
        assert xml.count(old) == 1
        xml = xml.replace(old, new)
    robot = load_urdf(
        xml,
        wheel_joints=("wheel_right_joint", "wheel_left_joint"),
        arm_joints=("arm_joint1", "arm_joint2"),
        end_effector_frame="end_effector_link",
        name="paper robot, axle moved",
    )
    assert robot.drive.axle_midpoint_m == pytest.approx((-0.2, 0.1), abs=1e-15)
    return robot


@pytest.fixture(params=["paper_robot", "tiago", "offset_robot"])
def robot(request):
    return request.getfixturevalue(request.param)


class P0Motion:
    """P0's forward speed and acceleration and the yaw rate and acceleration, from the twist and from Pinocchio."""

    def __init__(self, robot):
        self.robot = robot
        self.s = RollingConstraints(robot).S
        self.p0 = np.array([*robot.drive.axle_midpoint_m, 0.0])
        self.model = pin.Model(robot.model)
        frame = pin.Frame("P0", 1, robot.platform_frame_id, pin.SE3(np.eye(3), self.p0), pin.FrameType.OP_FRAME)
        self.frame = self.model.addFrame(frame)
        self.data = self.model.createData()

    def from_twist(self, nu, u):
        """(v_P0, omega, a_P0, alpha) from v = S nu and v' = S u: forward x, lateral y, yaw in the platform frame."""
        (vx, _, w), (ax, _, dw) = self.s[:3] @ nu, self.s[:3] @ u
        p0_y = self.p0[1]
        return np.array([vx - w * p0_y, w, ax - dw * p0_y, dw])

    def from_pinocchio(self, q, nu, u):
        """The same from a frame at P0: its LOCAL velocity and classical acceleration; and its lateral velocity."""
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, q, self.s @ nu, self.s @ u)
        vel = pin.getFrameVelocity(m, d, self.frame, pin.LOCAL)
        acc = pin.getFrameClassicalAcceleration(m, d, self.frame, pin.LOCAL)
        return np.array([vel.linear[0], vel.angular[2], acc.linear[0], acc.angular[2]]), vel.linear[1]


def _platform_rows(robot, platform, dt_s=DT):
    limits = replace(urdf_limits(robot), platform=platform)
    rows = limit_rows(robot, limits, RollingConstraints(robot).base_from_wheels, dt_s=dt_s)
    (out,) = [r for r in rows if isinstance(r, PlatformRows)]
    return out


def _random_state(robot, rng):
    coords = robot.neutral_coordinates(arm=rng.uniform(-1.0, 1.0, robot.n_arm))
    coords[:3] = rng.uniform(-2.0, 2.0, 3)
    coords[robot.wheel_v_indices] = rng.uniform(-3.0, 3.0, 2)
    q = robot.configuration(coords)
    wheel_rate = 0.5 / robot.drive.wheel_radius_m  # about 0.5 m/s at the rims
    nu = rng.normal(size=robot.n_nu)
    nu[:2] = wheel_rate * rng.uniform(-1.0, 1.0, 2)
    return q, nu, coords


def _row_state(q, nu, coords, u):
    return RowState(q, nu, coords, u, np.zeros(len(u)), lambda: None)


def test_the_two_independent_computations_of_p0s_motion_agree(robot, rng):
    """The twist and Pinocchio's frame at P0 agree, and P0 has no lateral velocity (it is on the axle)."""
    motion = P0Motion(robot)
    for _ in range(5):
        q, nu, _ = _random_state(robot, rng)
        u = rng.normal(size=robot.n_nu) * 5.0
        twist = motion.from_twist(nu, u)
        frame, lateral = motion.from_pinocchio(q, nu, u)
        scale = 1.0 + np.abs(motion.s @ nu).max() ** 2 + np.abs(motion.s @ u).max()
        np.testing.assert_allclose(frame, twist, rtol=0, atol=64 * EPS * scale)
        assert abs(lateral) <= 64 * EPS * scale


def test_the_rows_values_are_p0s_forward_acceleration_and_the_yaw_acceleration(robot, rng):
    rows = _platform_rows(robot, LIMITS)
    assert rows.level == Level.SOFT and not rows.counts_binding
    motion = P0Motion(robot)
    for _ in range(5):
        q, nu, coords = _random_state(robot, rng)
        u = rng.normal(size=robot.n_nu) * 5.0
        state = _row_state(q, nu, coords, u)
        bounds = rows.bounds(state)
        _, _, a, alpha = motion.from_twist(nu, u)
        frame = motion.from_pinocchio(q, nu, u)[0]
        scale = 1.0 + np.abs(motion.s @ nu).max() ** 2 + np.abs(motion.s @ u).max()
        for expected in ([a, alpha, a, alpha], frame[[2, 3, 2, 3]]):
            np.testing.assert_allclose(bounds.values, expected, rtol=0, atol=64 * EPS * scale)
        np.testing.assert_allclose(rows.matrix(state) @ u, bounds.values, rtol=0, atol=64 * EPS * scale)
        assert not rows.matrix(state)[:, 2:].any()  # nothing on the arm


@pytest.mark.parametrize("row, limit, wheels", [(0, 0.8, (1.0, 1.0)), (1, 0.6, (1.0, -1.0))])
def test_on_a_speed_bound_the_speed_reaches_the_limit_after_one_period(robot, rng, row, limit, wheels):
    """u moved along the wheels' ``wheels`` direction until the speed row's value is on its upper (lower) bound:
    then v + a dt = v_max (-v_max) for P0's forward speed (row 0) or the yaw rate (row 1)."""
    rows = _platform_rows(robot, LIMITS)
    motion = P0Motion(robot)
    direction = np.zeros(robot.n_nu)
    direction[:2] = wheels
    for _ in range(4):
        q, nu, coords = _random_state(robot, rng)
        u0 = rng.normal(size=robot.n_nu)
        along = rows.bounds(_row_state(q, nu, coords, direction)).values[row]
        at_u0 = rows.bounds(_row_state(q, nu, coords, u0))
        for side, bound in ((1.0, at_u0.upper[row]), (-1.0, at_u0.lower[row])):
            u = u0 + (bound - at_u0.values[row]) / along * direction
            now, accel = motion.from_twist(nu, u)[[row, row + 2]]
            frame = motion.from_pinocchio(q, nu, u)[0][[row, row + 2]]
            tol = 64 * EPS * max(1.0, abs(now), limit)
            assert now + accel * DT == pytest.approx(side * limit, abs=tol)
            assert frame[0] + frame[1] * DT == pytest.approx(side * limit, abs=tol)


@pytest.mark.parametrize("row, limit, wheels", [(2, 1.5, (1.0, 1.0)), (3, 2.0, (1.0, -1.0))])
def test_on_an_acceleration_bound_the_acceleration_is_the_limit(robot, rng, row, limit, wheels):
    rows = _platform_rows(robot, LIMITS)
    motion = P0Motion(robot)
    direction = np.zeros(robot.n_nu)
    direction[:2] = wheels
    q, nu, coords = _random_state(robot, rng)
    u0 = rng.normal(size=robot.n_nu)
    along = rows.bounds(_row_state(q, nu, coords, direction)).values[row]
    at_u0 = rows.bounds(_row_state(q, nu, coords, u0))
    assert at_u0.upper[row] == limit and at_u0.lower[row] == -limit  # whatever the state
    for side in (1.0, -1.0):
        u = u0 + (side * limit - at_u0.values[row]) / along * direction
        assert motion.from_twist(nu, u)[row] == pytest.approx(side * limit, abs=64 * EPS * (1.0 + limit))
        assert motion.from_pinocchio(q, nu, u)[0][row] == pytest.approx(side * limit, abs=64 * EPS * (1.0 + limit))


def test_no_platform_limit_no_row_and_one_row_per_limit_given(robot, rng):
    q, nu, coords = _random_state(robot, rng)
    state = _row_state(q, nu, coords, rng.normal(size=robot.n_nu))
    none = _platform_rows(robot, PlatformLimits())
    b = none.bounds(state)
    assert b.values.shape == b.lower.shape == b.upper.shape == (0,)
    assert none.matrix(state).shape == (0, robot.n_nu)
    default = limit_rows(robot, urdf_limits(robot), RollingConstraints(robot).base_from_wheels, dt_s=DT)
    assert [len(r.bounds(state).values) for r in default if isinstance(r, PlatformRows)] == [0]
    yaw_only = _platform_rows(robot, PlatformLimits(angular_acceleration_rad_s2=2.0))
    b = yaw_only.bounds(state)
    full = _platform_rows(robot, LIMITS).bounds(state)
    # the same row alone or among four: the product's kernel differs with the matrix's shape, so to rounding
    np.testing.assert_allclose(b.values, full.values[[3]], rtol=0, atol=16 * EPS * (1.0 + np.abs(full.values).max()))
    np.testing.assert_array_equal(b.upper, [2.0])
    np.testing.assert_array_equal(b.lower, [-2.0])
