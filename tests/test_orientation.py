import numpy as np
import pinocchio as pin
import pytest

from mobman.core.constraints import RollingConstraints
from mobman.core.orientation import OrientationTask, hand_angle_errors, log_jacobian_rate, orientation_rows
from mobman.core.outputs import OutputMap, end_effector, reference_point
from mobman.errors import InputError
from mobman.paths import OrientationSample
from tests.conftest import random_coords

H = 1e-4  # second differences: truncation ~H^2 |e''''| ~1e-8, round-off ~1e-16 / H^2 ~1e-8


def _target(kind, rng):
    """A target rotation moving with constant omega_d (kind "turning") or starting to turn at rate omega_d' (kind
    "accelerating") at t = 0, as a function of t: exp3 of a world rotation vector times R_d(0)."""
    r0 = pin.exp3(rng.normal(size=3))
    if kind == "turning":
        w = rng.normal(size=3)
        return lambda t: OrientationSample(pin.exp3(w * t) @ r0, w, np.zeros(3))
    beta = rng.normal(size=3)  # R_d = exp3(beta t^2 / 2) R_d(0): omega_d(0) = 0, omega_d'(0) = beta
    return lambda t: OrientationSample(pin.exp3(0.5 * beta * t * t) @ r0, beta * t, beta)


@pytest.mark.parametrize("kind", ["axis", "full"])
@pytest.mark.parametrize("target_kind", ["turning", "accelerating"])
def test_error_rate_and_drift_match_finite_differences_along_the_motion(tiago, rng, kind, target_kind):
    """e' = Phi_o nu - c_o and e'' = Phidot_o nu where nu' = 0: along q(t) = integrate(q0, t S nu) (constant v, so
    nu' = 0) and the moving target, by central differences of e(t)."""
    cons = RollingConstraints(tiago)
    om = OutputMap(tiago, [end_effector(tiago, dims=3), reference_point(0.3, 0.0)], cons.S, hand_motion=True)
    task = OrientationTask(kind, tool_axis=tuple(rng.normal(size=3)))
    for _ in range(5):
        q0 = tiago.configuration(random_coords(tiago, rng))
        nu = rng.normal(size=tiago.n_nu)
        v = cons.S @ nu
        target = _target(target_kind, rng)

        def error(t, q0=q0, v=v, target=target):
            q = pin.integrate(tiago.model, q0, t * v)
            return orientation_rows(task, om.evaluate(q, v).hand, target(t)).error

        rows = orientation_rows(task, om.evaluate(q0, v).hand, target(0.0))
        if rows.angle_rad > 3.0:  # log3 near pi: not the regime of the rows
            continue
        rate_fd = (error(H) - error(-H)) / (2 * H)
        accel_fd = (error(H) - 2 * error(0.0) + error(-H)) / H**2
        np.testing.assert_allclose(rows.error_rate, rate_fd, atol=1e-6)
        np.testing.assert_allclose(rows.phi @ nu - rows.target_rate, rows.error_rate, atol=1e-12)
        np.testing.assert_allclose(rows.drift, accel_fd, atol=2e-5 * max(1.0, np.abs(accel_fd).max()))


def test_the_log_jacobians_rate_matches_a_finite_difference(rng):
    """J_l' of the closed form and of the series (below 0.1 rad) against differences of Pinocchio's Jlog3."""
    for scale in (1e-4, 0.05, 0.5, 2.5):
        e = rng.normal(size=3)
        e *= scale / np.linalg.norm(e)
        de = rng.normal(size=3)
        h = 1e-6
        fd = (pin.Jlog3(pin.exp3(e + h * de)) - pin.Jlog3(pin.exp3(e - h * de))) / (2 * h)
        np.testing.assert_allclose(log_jacobian_rate(e, de), fd, atol=1e-8)


def test_the_axis_rows_vanish_on_target_and_measure_the_tilt(rng):
    a = rng.normal(size=3)
    task = OrientationTask("axis", tool_axis=tuple(a))
    r = pin.exp3(rng.normal(size=3))
    tilt = 0.3
    u = task.tangent_axes()
    tilted = r @ pin.exp3(tilt * u[:, 0])  # the hand turned by 0.3 rad about an axis orthogonal to a
    hand = _still_hand(tilted)
    rows = orientation_rows(task, hand, OrientationSample(r, np.zeros(3), np.zeros(3)))
    assert rows.angle_rad == pytest.approx(tilt, abs=1e-12)
    assert np.linalg.norm(rows.error) == pytest.approx(np.sin(tilt), abs=1e-12)
    spun = r @ pin.exp3(1.2 * np.array(task.tool_axis))  # turned about the tool axis only: no error
    rows = orientation_rows(task, _still_hand(spun), OrientationSample(r, np.zeros(3), np.zeros(3)))
    np.testing.assert_allclose(rows.error, 0.0, atol=1e-12)
    angles = hand_angle_errors(task, [tilted, spun], [r, r])
    np.testing.assert_allclose(angles, [tilt, 0.0], atol=1e-7)


def test_the_full_rows_are_the_rotation_vector_of_the_error(rng):
    task = OrientationTask("full")
    r_d = pin.exp3(rng.normal(size=3))
    err = np.array([0.1, -0.2, 0.3])
    rows = orientation_rows(task, _still_hand(r_d @ pin.exp3(err)), OrientationSample(r_d, np.zeros(3), np.zeros(3)))
    np.testing.assert_allclose(rows.error, err, atol=1e-12)
    assert rows.angle_rad == pytest.approx(np.linalg.norm(err), abs=1e-12)


def test_bad_tasks_are_refused():
    with pytest.raises(InputError, match="kind must be one of"):
        OrientationTask("yaw")
    with pytest.raises(InputError, match="nonzero"):
        OrientationTask("axis", tool_axis=(0.0, 0.0, 0.0))
    with pytest.raises(InputError, match="tool_axis"):
        OrientationTask("axis", tool_axis=(float("nan"), 0.0, 1.0))


def _still_hand(rotation):
    from mobman.core.orientation import HandMotion

    z = np.zeros(3)
    return HandMotion(rotation, z, np.zeros((3, 2)), np.zeros((3, 3)), z)


class _HeldPose:
    """The hand's start position and a fixed target orientation: a pose path that stands still."""

    def __init__(self, position, rotation):
        self.position, self.rotation = np.asarray(position, dtype=float), rotation

    def sample(self, t):
        from mobman.paths import PathSample

        z = np.zeros(3)
        return PathSample(self.position, z, z, OrientationSample(self.rotation, z, z))


@pytest.mark.parametrize("kind", ["axis", "full"])
def test_with_nothing_binding_each_orientation_row_decays_as_eq_23(tiago, kind):
    """The closed loop of the whole-body law on the exact model (nu' = u), integrated to 1e-12: every orientation
    row of e follows the closed form of e'' + Kd e' + Kp e = 0 to 1e-9, and the position stays on target."""
    from scipy.integrate import solve_ivp

    from mobman.control.gains import Gains, error_response
    from mobman.control.whole_body import CoordinationGains, WholeBodyController
    from mobman.core.dynamics import ReducedDynamics
    from mobman.core.preferred import preferred_configuration

    pref = preferred_configuration(tiago)
    dyn = ReducedDynamics(tiago, "full")
    task = OrientationTask(kind, tool_axis=(0.0, 0.0, 1.0))
    gains = CoordinationGains(orientation=Gains(25.0, 8.0))  # underdamped: the closed form oscillates
    law = WholeBodyController(
        dyn, pref.reference_point_m, ee_dims=3, preferred_arm_q=pref.arm_q, orientation=task, gains=gains
    )
    coords0 = tiago.neutral_coordinates(arm=pref.arm_q)
    q0 = tiago.configuration(coords0)
    start = law.outputs.evaluate(q0, np.zeros(tiago.nv))
    r_d = start.hand.rotation @ pin.exp3(np.array([0.15, -0.1, 0.05]))
    path = _HeldPose(start.y[:3], r_d)
    n = tiago.nv

    def rhs(t, x):
        coords, nu = x[:n], x[n:]
        out = law.compute(tiago.configuration(coords), nu, path.sample(t), coords)
        assert not out.damped
        return np.concatenate((tiago.coordinate_rates(coords, dyn.S @ nu), out.u))

    times = np.linspace(0.0, 1.0, 11)
    sol = solve_ivp(rhs, (0.0, 1.0), np.concatenate((coords0, np.zeros(tiago.n_nu))), method="DOP853",
                    t_eval=times, rtol=1e-12, atol=1e-12)  # fmt: skip
    assert sol.success
    errors, positions = [], []
    for x in sol.y.T:
        coords, nu = x[:n], x[n:]
        out = law.compute(tiago.configuration(coords), nu, path.sample(0.0), coords)
        errors.append(out.outputs.y[5:])
        positions.append(out.outputs.y[:3])
    errors = np.array(errors)
    e0 = errors[0]
    assert np.abs(e0).max() > 0.05  # a start off the target orientation
    for i in range(task.rows):
        expected = error_response(25.0, 8.0, e0[i], 0.0, times)
        np.testing.assert_allclose(errors[:, i], expected, atol=1e-9)
    np.testing.assert_allclose(np.array(positions), np.tile(start.y[:3], (len(times), 1)), atol=1e-9)


@pytest.mark.parametrize("kind", ["axis", "full"])
def test_at_velocity_level_each_orientation_row_decays_as_exp_minus_k_t(tiago, kind):
    """The velocity law on a robot whose joints follow its command (coords' = S nu_cmd), integrated to 1e-12, with a
    target orientation turning at a constant rate: every orientation row follows e(0) exp(-K_o t) to 1e-9, so the
    rows' target-rate term c_o cancels the target's motion exactly."""
    from scipy.integrate import solve_ivp

    from mobman.control.velocity import VelocityCoordinationLaw, VelocityGains
    from mobman.core.dynamics import ReducedDynamics
    from mobman.core.preferred import preferred_configuration
    from mobman.paths import PathSample

    pref = preferred_configuration(tiago)
    dyn = ReducedDynamics(tiago, "full")
    task = OrientationTask(kind, tool_axis=(0.0, 0.0, 1.0))
    k_o = 3.0
    law = VelocityCoordinationLaw(dyn, pref.reference_point_m, ee_dims=3, preferred_arm_q=pref.arm_q,
                                  orientation=task, gains=VelocityGains(orientation_per_s=k_o))  # fmt: skip
    coords0 = tiago.neutral_coordinates(arm=pref.arm_q)
    start = law.outputs.evaluate(tiago.configuration(coords0), np.zeros(tiago.nv))
    r0 = start.hand.rotation @ pin.exp3(np.array([0.12, -0.08, 0.1]))
    turning = np.array([0.0, 0.0, 0.2])  # the target turns about the vertical at 0.2 rad/s

    def target(t):
        z = np.zeros(3)
        return PathSample(start.y[:3], z, z, OrientationSample(pin.exp3(turning * t) @ r0, turning, z))

    def rhs(t, coords):
        cmd = law.command(tiago.configuration(coords), np.zeros(tiago.n_nu), target(t), coords, np.zeros(2))
        assert not cmd.damped
        return tiago.coordinate_rates(coords, dyn.S @ cmd.nu_cmd)

    times = np.linspace(0.0, 1.0, 11)
    sol = solve_ivp(rhs, (0.0, 1.0), coords0, method="DOP853", t_eval=times, rtol=1e-12, atol=1e-12)
    assert sol.success
    errors = []
    for t, coords in zip(times, sol.y.T):
        cmd = law.command(tiago.configuration(coords), np.zeros(tiago.n_nu), target(t), coords, np.zeros(2))
        errors.append(cmd.outputs.y[5:])
    errors = np.array(errors)
    assert np.abs(errors[0]).max() > 0.05
    np.testing.assert_allclose(errors, errors[0] * np.exp(-k_o * times)[:, None], atol=1e-9)
