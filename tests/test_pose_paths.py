"""Target orientations for the end effector (mobman.pose_paths): rotations, exact rates, keyframes, errors."""

import math

import numpy as np
import pinocchio as pin
import pytest

from mobman.errors import InputError
from mobman.paths import CallbackPath, CirclePath, FigureEightPath, OnlinePath, SplinePath, checked_sample
from mobman.pose_paths import (
    AxisTowardsPoint,
    FixedOrientation,
    LevelAxis,
    PosePath,
    SlerpOrientation,
    level_rotation,
    quintic_scaling,
)

UP = np.array([0.0, 0.0, 1.0])
# Central differences with H = 1e-5: the truncation error is ~H^2 |third derivative| / 6 ~ 1e-10 for these paths
# (rates of order 1 rad/s, changing over seconds), the round-off ~1e-16 / H ~ 1e-11; 1e-8 (relative to the rate,
# at least 1) leaves a wide margin over both and is still far below any real mistake (a wrong sign or a missing
# term is of the order of the rate itself).
H = 1e-5
FD_TOLERANCE = 1e-8
CIRCLE = CirclePath((1.0, 0.0, 0.7), 0.5, 0.3, 0.3)
SPLINE = SplinePath([0.0, 2.0, 5.0, 7.0], [[0.0, 0.0, 0.6], [1.0, 1.0, 0.9], [2.0, 0.0, 0.5], [2.5, -1.0, 0.8]])
KEY_TIMES = (0.5, 2.0, 4.5)
KEYS = (
    pin.exp3(np.array([0.1, -0.2, 0.3])),
    pin.exp3(np.array([1.2, 0.4, -0.7])),
    pin.exp3(np.array([-0.5, 2.0, 1.0])),
)


def rot(*r):
    return pin.exp3(np.array(r, dtype=float))


def assert_rotation(r):
    np.testing.assert_allclose(r.T @ r, np.eye(3), rtol=0, atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)


def fd_rates(orientation, t):
    """omega from R(t +- H) (world frame) and omega' from omega(t +- H), by central differences."""
    plus, minus = orientation(t + H), orientation(t - H)
    omega = pin.log3(plus.rotation @ minus.rotation.T) / (2 * H)
    omega_dot = (plus.angular_velocity_rad_s - minus.angular_velocity_rad_s) / (2 * H)
    return omega, omega_dot


def pose(position, orientation):
    path = PosePath(position, orientation)
    return lambda t: path.sample(t).orientation


MOVING = {
    "look-at on a 3-D circle": (pose(CIRCLE, AxisTowardsPoint((0.5, 2.0, 1.5), (0.0, 0.0, 1.0))), (0.3, 2.1, 7.7)),
    "look-at on an eight, tilted up": (
        pose(FigureEightPath((1.0, -0.5, 0.8), 0.8, 6.0), AxisTowardsPoint((3.0, 0.5, 0.2), (1, 2, -1), (0.2, 0, 1))),
        (0.4, 1.6, 4.1),
    ),
    "look-at on a spline": (pose(SPLINE, AxisTowardsPoint((1.0, -2.0, 1.2), (0.0, 1.0, 0.0))), (0.8, 3.1, 6.2)),
    "slerp": (pose(CIRCLE, SlerpOrientation(KEY_TIMES, KEYS)), (0.9, 1.4, 2.7, 4.0)),
}
STILL = {
    "fixed": pose(CIRCLE, FixedOrientation(rot(0.3, -1.0, 2.0))),
    "level": pose(CIRCLE, LevelAxis((1.0, 1.0, 0.0), near=rot(0.4, 0.1, -0.2))),
}


@pytest.mark.parametrize("name", MOVING)
def test_a_moving_orientation_is_a_rotation_whose_rates_are_its_derivatives(name):
    orientation, times = MOVING[name]
    for t in times:
        o = orientation(t)
        assert_rotation(o.rotation)
        omega, omega_dot = fd_rates(orientation, t)
        assert np.linalg.norm(o.angular_velocity_rad_s) > 1e-2  # the source turns: the comparison is not 0 == 0
        scale = max(1.0, float(np.linalg.norm(o.angular_velocity_rad_s)))
        np.testing.assert_allclose(o.angular_velocity_rad_s, omega, rtol=0, atol=FD_TOLERANCE * scale)
        scale = max(1.0, float(np.linalg.norm(o.angular_acceleration_rad_s2)))
        np.testing.assert_allclose(o.angular_acceleration_rad_s2, omega_dot, rtol=0, atol=FD_TOLERANCE * scale)


@pytest.mark.parametrize("name", STILL)
def test_a_fixed_orientation_is_a_rotation_that_stays_put(name):
    orientation = STILL[name]
    first = orientation(0.0)
    assert_rotation(first.rotation)
    for t in (0.7, 3.3, 12.0):
        o = orientation(t)
        np.testing.assert_array_equal(o.rotation, first.rotation)
        np.testing.assert_array_equal(o.angular_velocity_rad_s, np.zeros(3))
        np.testing.assert_array_equal(o.angular_acceleration_rad_s2, np.zeros(3))


@pytest.mark.parametrize("path", [CIRCLE, SPLINE], ids=["circle", "spline"])
def test_the_look_at_axis_points_from_the_target_at_the_point_and_keeps_its_side_axis_level(path):
    point, axis = np.array([0.5, 2.0, 1.5]), np.array([0.0, 0.0, 1.0])
    source = AxisTowardsPoint(point, axis)
    for t in np.linspace(0.0, 7.0, 15):
        s = path.sample(float(t))
        d = (point - s.position) / np.linalg.norm(point - s.position)
        r = source.orientation_at(float(t), s).rotation
        assert_rotation(r)
        np.testing.assert_allclose(r @ axis, d, rtol=0, atol=1e-12)
        # the hand's y axis is -(up x d) normalized (docstring: g2 = e_x x a for a = z), horizontal
        side = np.cross(UP, d) / np.linalg.norm(np.cross(UP, d))
        np.testing.assert_allclose(r @ np.array([0.0, -1.0, 0.0]), side, rtol=0, atol=1e-12)


def test_the_look_at_orientation_takes_a_non_unit_axis_as_its_direction():
    a = np.array([0.0, 3.0, 4.0])
    s = CIRCLE.sample(1.0)
    r = AxisTowardsPoint((0.0, 0.0, 0.0), a).orientation_at(1.0, s).rotation
    np.testing.assert_allclose(r @ (a / 5.0), -s.position / np.linalg.norm(s.position), rtol=0, atol=1e-12)


def test_slerp_passes_through_its_keyframes_at_rest_and_holds_before_and_after():
    source = SlerpOrientation(KEY_TIMES, KEYS)
    for t, key in zip(KEY_TIMES, KEYS):
        o = source.orientation_at(t, CIRCLE.sample(t))
        np.testing.assert_array_equal(o.rotation, key)  # exactly: the keyframes are rotations to 1e-16, kept as given
        np.testing.assert_array_equal(o.angular_velocity_rad_s, np.zeros(3))
        np.testing.assert_array_equal(o.angular_acceleration_rad_s2, np.zeros(3))
    for t, key in ((-3.0, KEYS[0]), (0.5 - 1e-9, KEYS[0]), (4.5 + 1e-9, KEYS[-1]), (100.0, KEYS[-1])):
        o = source.orientation_at(t, CIRCLE.sample(t))
        np.testing.assert_array_equal(o.rotation, key)
        assert not np.any(o.angular_velocity_rad_s) and not np.any(o.angular_acceleration_rad_s2)
    one = SlerpOrientation([1.0], [KEYS[1]])
    for t in (0.0, 1.0, 5.0):
        np.testing.assert_array_equal(one.orientation_at(t, CIRCLE.sample(t)).rotation, KEYS[1])


def test_slerp_rates_are_continuous_across_its_keyframes():
    source = SlerpOrientation(KEY_TIMES, KEYS)

    def at(t):
        return source.orientation_at(t, CIRCLE.sample(t))

    def segment(j):  # the angle [rad] and the duration [s] of segment j
        return float(np.linalg.norm(pin.log3(KEYS[j].T @ KEYS[j + 1]))), KEY_TIMES[j + 1] - KEY_TIMES[j]

    for k, t in enumerate(KEY_TIMES):
        sides = [j for j in (k - 1, k) if 0 <= j < len(KEYS) - 1]  # the segments ending and starting here
        # central differences straddle the keyframe: they match its rates (zero) only if both sides join. omega'
        # is continuous but its derivative jumps here, so the difference of omega is off by O(H), not O(H^2):
        # omega(t +- H) is at most 30 |r| (H / T)^2 / T on each side, so (omega(t + H) - omega(t - H)) / (2 H) is
        # at most 15 H sum |r| / T^3.
        omega, omega_dot = fd_rates(at, t)
        np.testing.assert_allclose(omega, 0.0, atol=FD_TOLERANCE)
        bound = 15 * H * sum(angle / duration**3 for angle, duration in map(segment, sides))
        assert np.linalg.norm(omega_dot) <= bound * (1 + 1e-6)
        # the left and right limits: |omega| <= 30 |r| eps^2 / T and |omega'| <= 60 |r| eps / T^2, eps = h / T
        # (from s' = 30 tau^2 (1 - tau)^2 and s'' = 60 tau (1 - tau)(1 - 2 tau) on either side of the keyframe)
        for j in sides:
            side = 1 if j == k else -1
            angle, duration = segment(j)
            for h in (1e-2, 1e-3, 1e-4):
                o = at(t + side * h)
                eps = h / duration
                assert np.linalg.norm(o.angular_velocity_rad_s) <= 30 * angle * eps**2 / duration * (1 + 1e-9)
                assert np.linalg.norm(o.angular_acceleration_rad_s2) <= 60 * angle * eps / duration**2 * (1 + 1e-9)
                assert np.linalg.norm(o.angular_acceleration_rad_s2) >= 30 * angle * eps / duration**2  # not 0 = 0


def test_slerp_turns_about_the_keyframes_axis_by_the_quintic_share_of_the_angle():
    a, b = rot(0.2, 0.1, -0.3), rot(0.2, 0.1, -0.3) @ rot(0.0, 0.0, 1.5)  # b = a turned 1.5 rad about a's z axis
    source = SlerpOrientation([1.0, 3.0], [a, b])
    for tau in (0.1, 0.5, 0.8):
        s, ds, dds = quintic_scaling(tau)
        o = source.orientation_at(1.0 + 2.0 * tau, CIRCLE.sample(0.0))
        np.testing.assert_allclose(a.T @ o.rotation, rot(0.0, 0.0, 1.5 * s), atol=1e-12)
        np.testing.assert_allclose(o.angular_velocity_rad_s, a[:, 2] * 1.5 * ds / 2.0, atol=1e-12)
        np.testing.assert_allclose(o.angular_acceleration_rad_s2, a[:, 2] * 1.5 * dds / 4.0, atol=1e-12)
    assert quintic_scaling(0.0) == (0.0, 0.0, 0.0)
    assert quintic_scaling(1.0) == pytest.approx((1.0, 0.0, 0.0), abs=1e-12)


NEARS = [np.eye(3), rot(0.4, -1.1, 0.3), rot(2.5, 0.3, 0.9), rot(0.0, math.pi - 1e-3, 0.0)]
AXES = [(0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.3, -2.0, 0.5), (0.0, 0.0, -1.0)]


@pytest.mark.parametrize("near", range(len(NEARS)))
@pytest.mark.parametrize("axis", AXES)
def test_level_rotation_turns_the_axis_up_by_the_smallest_turn_from_near(near, axis):
    near = NEARS[near]
    a = np.asarray(axis) / np.linalg.norm(axis)
    r = level_rotation(axis, near)
    assert_rotation(r)
    np.testing.assert_allclose(r @ a, UP, rtol=0, atol=1e-12)
    b = near @ a
    between = math.atan2(np.linalg.norm(np.cross(b, UP)), b @ UP)  # the angle from near a to up
    assert np.linalg.norm(pin.log3(r @ near.T)) == pytest.approx(between, abs=1e-9)
    np.testing.assert_array_equal(LevelAxis(axis, near).orientation_at(0.0, CIRCLE.sample(0.0)).rotation, r)


def test_level_rotation_turns_an_axis_pointing_down_by_half_a_turn_about_a_horizontal_axis():
    for axis in ((0.0, 0.0, -1.0), (0.0, 0.0, -2.0)):
        r = level_rotation(axis)
        np.testing.assert_allclose(r @ np.array([0.0, 0.0, -1.0]), UP, atol=1e-12)
        turn = pin.log3(r)
        assert np.linalg.norm(turn) == pytest.approx(math.pi, abs=1e-12)
        assert abs(turn[2]) < 1e-12  # about a horizontal axis
    np.testing.assert_array_equal(level_rotation((0.0, 0.0, 1.0)), np.eye(3))
    near_down = np.array([1e-9, 0.0, -1.0])  # almost straight down: still turned up, by almost half a turn
    np.testing.assert_allclose(level_rotation(near_down) @ (near_down / np.linalg.norm(near_down)), UP, atol=1e-12)


def test_a_rotation_slightly_off_is_made_orthonormal_and_one_far_off_is_refused():
    r = rot(0.3, 0.2, 0.1)
    fixed = FixedOrientation(r + 1e-9 * np.arange(9.0).reshape(3, 3))
    assert_rotation(fixed.rotation)
    np.testing.assert_allclose(fixed.rotation, r, atol=1e-8)
    with pytest.raises(InputError, match=r"fixed orientation rotation is not a rotation matrix: \|R\^T R - I\|"):
        FixedOrientation(r + 1e-5 * np.arange(9.0).reshape(3, 3))


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: FixedOrientation(np.diag([1.0, 1.0, -1.0])), r"not a rotation matrix: .* det R = -1 \(must be \+1\)"),
        (lambda: FixedOrientation(1.01 * np.eye(3)), "not a rotation matrix"),
        (lambda: FixedOrientation(np.eye(2)), r"fixed orientation rotation must have shape \(3, 3\)"),
        (lambda: FixedOrientation(np.full((3, 3), np.nan)), "fixed orientation rotation must be finite"),
        (lambda: level_rotation((0.0, 0.0, 0.0)), "level tool_axis_hand must not be zero"),
        (lambda: level_rotation((0.0, 0.0, 1.0), near=2 * np.eye(3)), "level near is not a rotation matrix"),
        (lambda: LevelAxis((0.0, 0.0, 0.0)), "level tool_axis_hand must not be zero"),
        (lambda: AxisTowardsPoint((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), "look-at tool_axis_hand must not be zero"),
        (lambda: AxisTowardsPoint((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0, 0, 0)), "look-at up must not be zero"),
        (lambda: SlerpOrientation([0.0, 1.0, 1.0], [np.eye(3)] * 3), r"strictly increasing: times_s\[2\] = 1 s"),
        (lambda: SlerpOrientation([0.0, 2.0, 1.0], [np.eye(3)] * 3), r"strictly increasing: times_s\[2\] = 1 s"),
        (lambda: SlerpOrientation([], np.zeros((0, 3, 3))), "at least one keyframe"),
        (lambda: SlerpOrientation([0.0, np.inf], [np.eye(3)] * 2), "slerp times_s must be finite"),
        (lambda: SlerpOrientation([0.0, 1.0], [np.eye(3)]), "one rotation per time: 2 times_s, 1 rotations"),
        (lambda: SlerpOrientation([0.0, 1.0], [np.eye(3), -np.eye(3)]), r"slerp rotations\[1\] is not a rotation"),
        (
            lambda: SlerpOrientation([0.0, 1.0, 2.0], [np.eye(3), rot(0, 0, 1), rot(0, 0, 1 + math.pi)]),
            r"slerp keyframes 1 and 2 \(t = 1 s and 2 s\) are 180 degrees apart",
        ),
        (lambda: PosePath(object(), FixedOrientation(np.eye(3))), "pose path position must be a path source"),
        (lambda: PosePath(CIRCLE, np.eye(3)), "pose path orientation must be an orientation source"),
    ],
)
def test_bad_orientation_sources_are_refused_naming_the_entry(make, message):
    with pytest.raises(InputError, match=message):
        make()


def test_the_look_at_orientation_refuses_a_planar_path_a_target_on_the_point_and_a_direction_along_up():
    start = np.array(CIRCLE.start_m)
    with pytest.raises(InputError, match=r"t = 1 s needs a 3-D position path \(x, y, z\), got a 2-D position sample"):
        PosePath(CirclePath((1.0, 0.0), 0.5, 0.3), AxisTowardsPoint(start, (0, 0, 1))).sample(1.0)
    on_path = PosePath(CIRCLE, AxisTowardsPoint(start, (0, 0, 1)))
    with pytest.raises(
        InputError, match=r"t = 0 s: the target position .* is within 1e-06 m of the point .* undefined"
    ):
        on_path.sample(0.0)
    on_path.sample(1.0)  # elsewhere on the circle the point is off the target: fine
    above = PosePath(CIRCLE, AxisTowardsPoint(start + [0.0, 0.0, 0.5], (0, 0, 1)))
    with pytest.raises(InputError, match=r"t = 0 s: the direction to the point .* is parallel to up .* roll"):
        above.sample(0.0)


def test_checked_sample_keeps_a_pose_paths_orientation_and_its_position():
    source = SlerpOrientation(KEY_TIMES, KEYS)
    path = PosePath(CIRCLE, source)
    for t in (0.2, 1.1, 3.0):
        s = checked_sample(path, t, 3)
        np.testing.assert_array_equal(s.position, CIRCLE.sample(t).position)
        np.testing.assert_array_equal(s.velocity, CIRCLE.sample(t).velocity)
        expected = source.orientation_at(t, CIRCLE.sample(t))
        assert s.orientation is not None
        for got, want in zip(s.orientation, expected):
            np.testing.assert_array_equal(got, want)
    with pytest.raises(InputError, match="must have shape"):
        checked_sample(path, 1.0, 2)  # the position's dimension is still checked


def test_a_pose_path_answers_for_its_position_path_when_inspected():
    still = FixedOrientation(np.eye(3))
    assert PosePath(CIRCLE, still).known_in_advance
    assert PosePath(SPLINE, still).known_in_advance
    assert not PosePath(OnlinePath((0.0, 0.0, 0.7)), still).known_in_advance

    def line(t):
        return np.array([t, 0.0, 0.7]), np.array([1.0, 0.0, 0.0]), np.zeros(3)

    assert PosePath(CallbackPath(line, dims=3, known_in_advance=True), still).known_in_advance
    assert not PosePath(CallbackPath(line, dims=3), still).known_in_advance
    assert PosePath(CallbackPath(line, dims=3), still).dims == 3
    assert getattr(PosePath(CIRCLE, still), "dims", None) is None  # the circle has none either


def test_feasibility_checks_a_pose_path_as_its_position_path(tiago):
    from mobman.sim.feasibility import path_infeasibilities

    high = CirclePath((0.6, 0.0, 2.59), 1.0, 0.3)
    found = path_infeasibilities(tiago, PosePath(high, LevelAxis((0.0, 0.0, 1.0))), 10.0)
    assert [f.text for f in found] == [f.text for f in path_infeasibilities(tiago, high, 10.0)]
    assert [f.what for f in found] == ["height"]


def test_the_sources_parameters_are_frozen_and_their_arrays_read_only():
    import dataclasses

    fixed, level = FixedOrientation(((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))), LevelAxis((0, 1, 0))
    look = AxisTowardsPoint((1.0, 2.0, 3.0), (0, 0, 2))
    with pytest.raises(dataclasses.FrozenInstanceError):
        fixed.rotation = np.eye(3)
    for array in (fixed.rotation, level.rotation, level.tool_axis_hand, look.point_m, look.tool_axis_hand, look.up):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 7.0
    np.testing.assert_array_equal(look.tool_axis_hand, [0.0, 0.0, 1.0])  # normalized
    o = fixed.orientation_at(0.0, CIRCLE.sample(0.0))
    o.rotation[0, 0] = 7.0  # a sample is the caller's own copy
    assert fixed.rotation[0, 0] == 1.0
