"""Paper mode in closed form: the platform-only dynamics and the Pr law as a few dozen float operations.

In paper mode (the seed's model) the plant is the platform alone, its inputs
are the two wheel torques and the output is the reference point Pr. In
Pinocchio's coordinates (root velocity in the platform frame, S constant, see
:mod:`mobman.core.constraints`) three facts make every term closed form:

* H = S^T M S is constant: the platform's inertia is fixed in its own frame and
  the wheels are axisymmetric about their axles;
* the bias S^T h(q, S nu) does not depend on q and is a quadratic form in nu
  (level ground: gravity does no work on the planar motion, h = C(v) v):
  ``bias_k = b0_k + sum_ij T_kij nu_i nu_j``;
* Pr is fixed on the platform at r = (r_x, r_y), so with R = R(phi) and the
  constant 2 x 2 map L from wheel rates to Pr's platform-frame velocity,

      y = p + R r,   Phi = R L   (eq. 20),   Phidot nu = omega J y'   (eq. 22)

  with J = [[0, -1], [1, 0]] and omega the yaw rate.

:class:`PaperModeModel` reads H, b0, T, the wheel-to-platform map G and L from
Pinocchio once (H and the bias by polarization of
:meth:`mobman.core.dynamics.ReducedDynamics.inertia_and_bias`) and *checks* the
three facts at random states, so a platform for which they fail (a wheel whose
inertia is not symmetric about its axle, say) is refused with a
:class:`ModelError` instead of being simulated wrongly. At run time no
Pinocchio call and no NumPy temporary is made: for 2 x 2 systems their
per-call overhead would be most of the cost.

The law is :class:`mobman.control.linearizing.LinearizingController`'s (eq. 18, 22, 23,
with its smooth damped least squares below ``damping_threshold``), and the
plant step is :func:`mobman.sim.integrators.rk4_step`'s scheme; the tests compare
both with the general Pinocchio path.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from mobman import _linalg
from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.control.decoupling import damping
from mobman.control.gains import Gains, commanded_acceleration
from mobman.control.linearizing import ControlOutput
from mobman.core.dynamics import ReducedDynamics
from mobman.core.outputs import OutputState
from mobman.errors import InputError, ModelError, SingularityError
from mobman.se2 import rotation_matrix

#: Relative tolerance of the construction-time checks of the closed form against Pinocchio.
#: The terms agree to rounding (~1e-15 relative); 1e-10 leaves room for ill-scaled models while
#: catching any physical dependence on the configuration (a non-axisymmetric wheel shifts H by
#: its inertia asymmetry, many orders above this).
CHECK_RTOL = 1e-10

Mat2 = tuple[tuple[float, float], tuple[float, float]]


class PlatformState(NamedTuple):
    """The platform-only state in plain floats.

    x_m, y_m, heading_rad: platform frame in the world; wheel_r_rad, wheel_l_rad: wheel angles;
    rate_r, rate_l: wheel rates nu [rad/s].
    """

    x_m: float
    y_m: float
    heading_rad: float
    wheel_r_rad: float
    wheel_l_rad: float
    rate_r: float
    rate_l: float


class LawOutput(NamedTuple):
    """One evaluation of the closed-form law.

    tau_r, tau_l: wheel torques [N m]; u_r, u_l: commanded nudot [rad/s^2];
    y_x, y_y: Pr [m]; yd_x, yd_y: Pr's velocity [m/s]; sigma_min: smallest singular value of Phi;
    damped: whether damped least squares was used.
    """

    tau_r: float
    tau_l: float
    u_r: float
    u_l: float
    y_x: float
    y_y: float
    yd_x: float
    yd_y: float
    sigma_min: float
    damped: bool


def _mat2(a: FloatArray) -> Mat2:
    return (float(a[0, 0]), float(a[0, 1])), (float(a[1, 0]), float(a[1, 1]))


class PaperModeModel:
    """Closed-form platform dynamics, Pr kinematics and linearizing law of paper mode.

    Args:
        dynamics: ``ReducedDynamics(robot, "paper")``.
        reference_point_m: Pr (x, y) in the platform frame [m].
        gains: Kp, Kd of eq. (23).
        damping_threshold: eps of the damped least squares (see :mod:`mobman.control.linearizing`).
        n_checks: random states at which the closed form is checked against Pinocchio.
        seed: seed of those states.

    Attributes:
        inertia, inertia_inv: H and H^-1 [kg m^2] and [1/(kg m^2)], 2 x 2 nested tuples.
        bias0, bias_quadratic: the bias S^T h = b0 + (a n0^2 + m n0 n1 + c n1^2) per row [N m], with
            ``bias_quadratic[k] = (a, m, c)`` for row k (right, left wheel).
        base_from_wheels: G, platform-frame (forward, lateral, yaw) rates per wheel rate.
        local_phi: L, Pr's platform-frame velocity per wheel rate [m/rad].
        sigma_min: smallest singular value of Phi = R L (constant).

    Raises:
        ModelError: the platform's reduced inertia varies with the configuration, or its bias is not
            a configuration-independent quadratic form of nu.
    """

    def __init__(
        self,
        dynamics: ReducedDynamics,
        reference_point_m: tuple[float, float],
        gains: Gains,
        *,
        damping_threshold: float = 1e-2,
        n_checks: int = 6,
        seed: int = 0,
    ):
        if dynamics.mode != "paper" or dynamics.robot.n_nu != 2:
            raise InputError("the closed form is for paper mode: ReducedDynamics(robot, 'paper')")
        platform = dynamics.robot
        if platform.nv != 5:
            raise ModelError(f"the platform-only model of {platform.name} has nv = {platform.nv}, expected 5")
        self.dynamics = dynamics
        self.wheel_v_indices = tuple(int(i) for i in platform.wheel_v_indices)
        q0 = pin.neutral(platform.model)
        eye = np.eye(2)
        big_h, b0 = dynamics.inertia_and_bias(q0, np.zeros(2))
        b_i = [dynamics.inertia_and_bias(q0, eye[i])[1] - b0 for i in range(2)]
        mixed = dynamics.inertia_and_bias(q0, eye[0] + eye[1])[1] - b0 - b_i[0] - b_i[1]
        # polarization of the quadratic form: b(e0) - b0 = a, b(e1) - b0 = c, b(e0 + e1) - b0 - a - c = m
        self.inertia: Mat2 = _mat2(big_h)
        self.inertia_inv: Mat2 = _mat2(np.linalg.inv(big_h))
        self.bias0 = (float(b0[0]), float(b0[1]))
        self.bias_quadratic = tuple((float(b_i[0][k]), float(mixed[k]), float(b_i[1][k])) for k in range(2))
        g = dynamics.constraints.base_from_wheels
        self.base_from_wheels = tuple((float(g[i, 0]), float(g[i, 1])) for i in range(3))
        rx = finite_float("reference point x", reference_point_m[0])
        ry = finite_float("reference point y", reference_point_m[1])
        self.reference_point_m = (rx, ry)
        # L: Pr's platform-frame velocity per unit wheel rate, (v_x - omega r_y, v_y + omega r_x)
        self.local_phi: Mat2 = _mat2(np.array([g[0] - ry * g[2], g[1] + rx * g[2]]))
        kp, kd = gains.matrices(2)
        self.kp: Mat2 = _mat2(kp)
        self.kd: Mat2 = _mat2(kd)
        self.damping_threshold = finite_float("damping_threshold", damping_threshold, nonnegative=True)
        (a, b), (c, d) = self.local_phi
        # Phi = R(phi) L: its singular values are L's, constant over the run
        self.sigma_min = _linalg.smallest_singular_value_2x2(a, b, c, d)
        if self.sigma_min == 0.0 and self.damping_threshold == 0.0:
            raise SingularityError.decoupling("singular", 0.0)
        self._bias = self._make_bias()
        self._check(n_checks, seed)
        #: :meth:`rk4_step` on a plain 7-tuple, for inner loops
        self.rk4_tuple = self._make_rk4()
        #: :meth:`law` returning a plain tuple in :class:`LawOutput`'s order, for inner loops
        self.law_tuple = self._make_law()

    # -- construction-time checks ------------------------------------------------------------
    def _check(self, n_checks: int, seed: int) -> None:
        dyn, platform = self.dynamics, self.dynamics.robot
        rng = np.random.default_rng(seed)
        h_ref = np.array(self.inertia)
        scale_h = max(1.0, float(np.abs(h_ref).max()))
        for _ in range(n_checks):
            coords = np.concatenate([rng.uniform(-5.0, 5.0, 2), rng.uniform(-math.pi, math.pi, 3)])
            nu = rng.uniform(-5.0, 5.0, 2)
            q = platform.configuration_unchecked(coords)
            big_h, bias = dyn.inertia_and_bias(q, nu)
            gap_h = float(np.abs(big_h - h_ref).max())
            if gap_h > CHECK_RTOL * scale_h:
                raise ModelError(
                    f"paper mode needs a constant reduced inertia H = S^T M S, but H of {platform.name} changes by "
                    f"{gap_h:.3g} with the configuration (is a wheel's inertia not symmetric about its axle?)"
                )
            gap_b = float(np.abs(bias - np.array(self.bias(float(nu[0]), float(nu[1])))).max())
            if gap_b > CHECK_RTOL * scale_h * (1.0 + float(nu @ nu)):
                raise ModelError(
                    f"paper mode needs a bias S^T h that is a configuration-independent quadratic form of the wheel "
                    f"rates; for {platform.name} it is off by {gap_b:.3g} N m (is the ground not level?)"
                )

    # -- dynamics ----------------------------------------------------------------------------
    def bias(self, n0: float, n1: float) -> tuple[float, float]:
        """S^T h at wheel rates (n0, n1) [N m] (any configuration)."""
        return self._bias(n0, n1)

    def nu_rate(self, n0: float, n1: float, tau0: float, tau1: float) -> tuple[float, float]:
        """nudot = H^-1 (tau - S^T h) (eq. 16) [rad/s^2]."""
        b0, b1 = self._bias(n0, n1)
        (i00, i01), (i10, i11) = self.inertia_inv
        r0, r1 = tau0 - b0, tau1 - b1
        return i00 * r0 + i01 * r1, i10 * r0 + i11 * r1

    def torque(self, n0: float, n1: float, u0: float, u1: float) -> tuple[float, float]:
        """tau = H u + S^T h (eq. 18): the torques that make nudot = u [N m]."""
        b0, b1 = self._bias(n0, n1)
        (h00, h01), (h10, h11) = self.inertia
        return h00 * u0 + h01 * u1 + b0, h10 * u0 + h11 * u1 + b1

    def rk4_step(self, s: PlatformState, tau0: float, tau1: float, dt: float) -> PlatformState:
        """One classical RK4 step of length ``dt`` [s] with the torques held.

        As :func:`mobman.sim.integrators.rk4_step`.

        Only the heading and the wheel rates enter the rates: x, y and the wheel angles are integrals.
        """
        return PlatformState(*self.rk4_tuple(s, tau0, tau1, dt))

    def _make_bias(self) -> Callable[[float, float], tuple[float, float]]:
        """S^T h = b0 + (a n0^2 + m n0 n1 + c n1^2) per row, as a closure over the constants."""
        c0, c1 = self.bias0
        (a0, m0, q0), (a1, m1, q1) = self.bias_quadratic

        def bias(n0: float, n1: float) -> tuple[float, float]:
            s00, s01, s11 = n0 * n0, n0 * n1, n1 * n1
            return c0 + a0 * s00 + m0 * s01 + q0 * s11, c1 + a1 * s00 + m1 * s01 + q1 * s11

        return bias

    def _make_rk4(self) -> Callable[[tuple[float, ...], float, float, float], tuple[float, ...]]:
        """:meth:`rk4_step` as a closure over the constants.

        Local lookups only: about 3x faster than method calls and attribute access in the inner loop.
        """
        (g00, g01), (g10, g11), (g20, g21) = self.base_from_wheels
        (i00, i01), (i10, i11) = self.inertia_inv
        c0, c1 = self.bias0
        (a0, m0, q0), (a1, m1, q1) = self.bias_quadratic
        cos, sin = math.cos, math.sin

        def rates(ph: float, n0: float, n1: float, t0: float, t1: float) -> tuple[float, float, float, float, float]:
            """World-frame platform velocity, yaw rate and nudot = H^-1 (tau - S^T h) at one RK4 stage.

            S^T h and R(phi) are written out: calls to :meth:`bias` and :func:`mobman.se2.rotate_xy` would double the
            step's cost; ``test_paper_mode`` pins both against them.
            """
            s00, s01, s11 = n0 * n0, n0 * n1, n1 * n1
            r0 = t0 - c0 - a0 * s00 - m0 * s01 - q0 * s11
            r1 = t1 - c1 - a1 * s00 - m1 * s01 - q1 * s11
            vx, vy, c, sn = g00 * n0 + g01 * n1, g10 * n0 + g11 * n1, cos(ph), sin(ph)
            return c * vx - sn * vy, sn * vx + c * vy, g20 * n0 + g21 * n1, i00 * r0 + i01 * r1, i10 * r0 + i11 * r1

        def step(s: tuple[float, ...], t0: float, t1: float, dt: float) -> tuple[float, ...]:
            h2 = 0.5 * dt
            ph, n0, n1 = s[2], s[5], s[6]
            x1, y1, p1, a1, b1 = rates(ph, n0, n1, t0, t1)
            mr, ml = n0 + h2 * a1, n1 + h2 * b1
            x2, y2, p2, a2, b2 = rates(ph + h2 * p1, mr, ml, t0, t1)
            kr, kl = n0 + h2 * a2, n1 + h2 * b2
            x3, y3, p3, a3, b3 = rates(ph + h2 * p2, kr, kl, t0, t1)
            er, el = n0 + dt * a3, n1 + dt * b3
            x4, y4, p4, a4, b4 = rates(ph + dt * p3, er, el, t0, t1)
            w = dt / 6.0
            return (
                s[0] + w * (x1 + 2.0 * x2 + 2.0 * x3 + x4),
                s[1] + w * (y1 + 2.0 * y2 + 2.0 * y3 + y4),
                ph + w * (p1 + 2.0 * p2 + 2.0 * p3 + p4),
                s[3] + w * (n0 + 2.0 * mr + 2.0 * kr + er),
                s[4] + w * (n1 + 2.0 * ml + 2.0 * kl + el),
                n0 + w * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
                n1 + w * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
            )

        return step

    # -- the law -----------------------------------------------------------------------------
    def law(
        self,
        x: float,
        y: float,
        heading: float,
        n0: float,
        n1: float,
        y_des: tuple[float, float],
        yd_des: tuple[float, float],
        ydd_des: tuple[float, float],
    ) -> LawOutput:
        """Eq. (23), (22), (18) for Pr at a platform pose and wheel rates, with the desired output (world frame).

        The pose is (x, y, heading) [m, m, rad], the wheel rates (n0, n1) [rad/s]; the desired output is Pr's position,
        velocity and acceleration in the world frame.
        """
        return LawOutput(*self.law_tuple(x, y, heading, n0, n1, y_des, yd_des, ydd_des))

    def _make_law(self) -> Callable[..., tuple[float, float, float, float, float, float, float, float, float, bool]]:
        rx, ry = self.reference_point_m
        (l00, l01), (l10, l11) = self.local_phi
        g20, g21 = self.base_from_wheels[2]
        (kp00, kp01), (kp10, kp11) = self.kp
        (kd00, kd01), (kd10, kd11) = self.kd
        (h00, h01), (h10, h11) = self.inertia
        bias = self._bias
        sigma, eps = self.sigma_min, self.damping_threshold
        damped = sigma < eps
        # u = Phi^T (Phi Phi^T + lambda^2 I)^-1 w below eps, with lambda^2 = eps^2 (1 - (sigma / eps)^2)
        lam2 = damping(sigma, eps) if damped else 0.0
        cos, sin = math.cos, math.sin

        def law(
            x: float,
            y: float,
            heading: float,
            n0: float,
            n1: float,
            y_des: tuple[float, float],
            yd_des: tuple[float, float],
            ydd_des: tuple[float, float],
        ) -> tuple[float, float, float, float, float, float, float, float, float, bool]:
            c, s = cos(heading), sin(heading)
            p00, p01, p10, p11 = c * l00 - s * l10, c * l01 - s * l11, s * l00 + c * l10, s * l01 + c * l11
            y0, y1 = x + c * rx - s * ry, y + s * rx + c * ry  # p + R r, written out as in rates()
            yd0, yd1 = p00 * n0 + p01 * n1, p10 * n0 + p11 * n1
            omega = g20 * n0 + g21 * n1
            e0, e1 = y_des[0] - y0, y_des[1] - y1
            ed0, ed1 = yd_des[0] - yd0, yd_des[1] - yd1
            # w = v_cmd - Phidot nu with Phidot nu = omega (-y'_y, y'_x)
            w0 = ydd_des[0] + kd00 * ed0 + kd01 * ed1 + kp00 * e0 + kp01 * e1 + omega * yd1
            w1 = ydd_des[1] + kd10 * ed0 + kd11 * ed1 + kp10 * e0 + kp11 * e1 - omega * yd0
            if damped:
                a, b, d = p00 * p00 + p01 * p01 + lam2, p00 * p10 + p01 * p11, p10 * p10 + p11 * p11 + lam2
                det = a * d - b * b
                z0, z1 = (d * w0 - b * w1) / det, (a * w1 - b * w0) / det
                u0, u1 = p00 * z0 + p10 * z1, p01 * z0 + p11 * z1
            else:
                det = p00 * p11 - p01 * p10
                u0, u1 = (p11 * w0 - p01 * w1) / det, (p00 * w1 - p10 * w0) / det
            b0, b1 = bias(n0, n1)
            t0 = h00 * u0 + h01 * u1 + b0
            t1 = h10 * u0 + h11 * u1 + b1
            return t0, t1, u0, u1, y0, y1, yd0, yd1, sigma, damped

        return law

    def compute(
        self, q: FloatArray, nu: FloatArray, y_des: FloatArray, yd_des: FloatArray, ydd_des: FloatArray
    ) -> ControlOutput:
        """:meth:`law` in the form of :meth:`mobman.control.linearizing.LinearizingController.compute`.

        It has that method's signature and result (``q``: the platform-only configuration).
        """
        heading = math.atan2(float(q[3]), float(q[2]))
        n0, n1 = float(nu[0]), float(nu[1])
        out = self.law(
            float(q[0]),
            float(q[1]),
            heading,
            n0,
            n1,
            (float(y_des[0]), float(y_des[1])),
            (float(yd_des[0]), float(yd_des[1])),
            (float(ydd_des[0]), float(ydd_des[1])),
        )
        rot = rotation_matrix(heading)
        rx, ry = self.reference_point_m
        jac = np.zeros((2, 5))
        jac[:, :3] = rot @ np.array([[1.0, 0.0, -ry], [0.0, 1.0, rx]])
        phi = rot @ np.array(self.local_phi)
        omega = self.base_from_wheels[2][0] * n0 + self.base_from_wheels[2][1] * n1
        y_dot = np.array([out.yd_x, out.yd_y])
        state = OutputState(
            y=np.array([out.y_x, out.y_y]),
            y_dot=y_dot,
            jacobian=jac,
            phi=phi,
            phi_dot_nu=omega * np.array([-y_dot[1], y_dot[0]]),
        )
        v_cmd = commanded_acceleration(
            np.array(self.kp), np.array(self.kd), np.asarray(y_des, float), np.asarray(yd_des, float),
            np.asarray(ydd_des, float), state.y, y_dot,
        )  # fmt: skip
        return ControlOutput(
            tau=np.array([out.tau_r, out.tau_l]),
            u=np.array([out.u_r, out.u_l]),
            v_cmd=v_cmd,
            outputs=state,
            sigma_min=out.sigma_min,
            damped=out.damped,
        )
