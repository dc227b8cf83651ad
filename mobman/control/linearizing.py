"""Input-output linearizing control through the decoupling matrix (seed eq. 18, 22, 23).

For stacked outputs y with desired y_des(t) and its derivatives:

    v_cmd = ydd_des + Kd (yd_des - yd) + Kp (y_des - y)          (eq. 23, :mod:`mobman.control.gains`)
    u     = Phi^+ (v_cmd - Phidot nu)                              (eq. 22, :mod:`mobman.control.decoupling`)
    tau   = H (u - f2) = S^T M S (u - f2)                          (eq. 18, :mod:`mobman.core.dynamics`)

With the exact model the closed loop is ydd = v_cmd, so the tracking error
e = y_des - y obeys e'' + Kd e' + Kp e = 0.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman.control.decoupling import DecouplingSolver
from mobman.control.gains import Gains, commanded_acceleration
from mobman.core.dynamics import ReducedDynamics
from mobman.core.outputs import OutputMap, OutputState
from mobman.errors import InputError


class ControlOutput(NamedTuple):
    """What the controller computed at one sample (a named tuple: built once per control period).

    Attributes:
        tau: joint torques (right wheel, left wheel, arm joints) [N m] (or [N] for prismatic joints).
        u: commanded nudot, (n_nu,).
        v_cmd: commanded output acceleration of eq. (23) [m/s^2].
        outputs: the output state the law used.
        sigma_min: smallest singular value of Phi.
        damped: whether damped least squares was used.
        relaxation: what the robot's limits changed (:class:`mobman.control.constrained.Relaxation`), or
            None for a law without limits.
    """

    tau: FloatArray
    u: FloatArray
    v_cmd: FloatArray
    outputs: OutputState
    sigma_min: float
    damped: bool
    relaxation: Any = None


class LinearizingController:
    """Computes eq. (18), (22), (23) for a reduced-dynamics model and stacked outputs.

    Args:
        dynamics: the controller's model of the robot (it may differ from the plant's).
        outputs: the output map, built on ``dynamics.robot`` and ``dynamics.S``.
        gains: Kp, Kd.
        weight: W of the weighted least-norm inverse, (n_nu, n_nu) SPD; default identity.
        damping_threshold: eps: below this smallest singular value of Phi, damped least squares
            (see the module docstring); 0 turns damping off.
    """

    def __init__(
        self,
        dynamics: ReducedDynamics,
        outputs: OutputMap,
        gains: Gains,
        *,
        weight: ArrayLike | None = None,
        damping_threshold: float = 1e-2,
    ):
        if outputs.robot is not dynamics.robot:
            raise InputError("the output map must be built on the same robot model as the dynamics")
        n_nu = dynamics.robot.n_nu
        if outputs.dim > n_nu:
            raise InputError(
                f"{outputs.dim} output coordinates but only {n_nu} inputs: the outputs cannot be decoupled"
            )
        self.dynamics = dynamics
        self.outputs = outputs
        self.gains = gains
        self.kp, self.kd = gains.matrices(outputs.dim)
        self.solver = DecouplingSolver(n_nu, weight=weight, damping_threshold=damping_threshold)

    def solve_decoupling(self, phi: FloatArray, w: FloatArray) -> tuple[FloatArray, float, bool]:
        """u = Phi^+ w (see :class:`DecouplingSolver`); returns (u, sigma_min, damped)."""
        return self.solver(phi, w)

    def compute(
        self, q: FloatArray, nu: FloatArray, y_des: FloatArray, yd_des: FloatArray, ydd_des: FloatArray
    ) -> ControlOutput:
        """Torques for state (q, nu) of the controller's model and the desired output trajectory sample."""
        v = self.dynamics.S @ nu
        out = self.outputs.evaluate(q, v)
        v_cmd = commanded_acceleration(self.kp, self.kd, y_des, yd_des, ydd_des, out.y, out.y_dot)
        u, sigma_min, damped = self.solve_decoupling(out.phi, v_cmd - out.phi_dot_nu)
        tau = self.dynamics.linearizing_torque(q, nu, u)
        return ControlOutput(tau=tau, u=u, v_cmd=v_cmd, outputs=out, sigma_min=sigma_min, damped=damped)
