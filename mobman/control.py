"""Input-output linearizing control through the decoupling matrix (seed eq. 18, 22, 23).

For stacked outputs y with desired y_des(t) and its derivatives:

    v_cmd = ydd_des + Kd (yd_des - yd) + Kp (y_des - y)          (eq. 23)
    u     = Phi^+ (v_cmd - Phidot nu)                              (eq. 22)
    tau   = H (u - f2) = S^T M S (u - f2)                          (eq. 18)

With the exact model the closed loop is ydd = v_cmd, so the tracking error
e = y_des - y obeys e'' + Kd e' + Kp e = 0.

Phi^+: Phi^-1 when Phi is square. When there are more inputs than outputs,
the weighted least-norm solution u = W^-1 Phi^T (Phi W^-1 Phi^T)^-1 w, which
minimizes u^T W u among all u with Phi u = w; the default weight W = I.
Near a singularity, when the smallest singular value sigma of Phi drops below
``damping_threshold`` eps (default 0.01), the damped least-squares solution
u = W^-1 Phi^T (Phi W^-1 Phi^T + lambda^2 I)^-1 w is used, with the damping
lambda^2 = eps^2 (1 - (sigma / eps)^2) growing smoothly from 0 at sigma = eps
(so u is continuous) to eps^2 at sigma = 0. Along the weakest direction the
inverse then has gain sigma / eps^2 <= 1 / eps = 100 instead of 1 / sigma. The event is reported in
:attr:`ControlOutput.damped`; an exactly singular or non-finite Phi raises
:class:`SingularityError`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mobman import _linalg
from mobman._validation import finite_array, finite_float
from mobman.dynamics import ReducedDynamics
from mobman.errors import InputError, SingularityError
from mobman.model import FloatArray
from mobman.outputs import OutputMap, OutputState


def _gain_matrix(name: str, value: ArrayLike, dim: int) -> FloatArray:
    arr = np.asarray(value, dtype=float) if not np.isscalar(value) else None
    if arr is None or arr.ndim == 0:
        k = finite_float(name, value, positive=True)
        return k * np.eye(dim)
    if arr.ndim == 1:
        vec = finite_array(name, arr, (dim,))
        if np.any(vec <= 0):
            raise InputError(f"{name} must be positive, got {vec}")
        return np.diag(vec)
    mat = finite_array(name, arr, (dim, dim))
    if not np.allclose(mat, mat.T, atol=1e-12 * max(1.0, np.abs(mat).max())):
        raise InputError(f"{name} must be symmetric, got {mat}")
    if np.linalg.eigvalsh(mat).min() <= 0:
        raise InputError(f"{name} must be positive definite, eigenvalues {np.linalg.eigvalsh(mat)}")
    return mat


@dataclass(frozen=True)
class Gains:
    """Proportional and derivative gains of eq. (23): scalars, per-output vectors or SPD matrices.

    Attributes:
        kp: proportional gain [1/s^2].
        kd: derivative gain [1/s].
    """

    kp: float | tuple[float, ...] = 4.0
    kd: float | tuple[float, ...] = 4.0

    def __post_init__(self) -> None:
        for name in ("kp", "kd"):
            value = getattr(self, name)
            arr = np.asarray(value, dtype=float) if not isinstance(value, (int, float)) else np.asarray(float(value))
            if arr.size == 0 or not np.all(np.isfinite(arr)):
                raise InputError(f"gain {name} must be finite, got {value!r}")
            if arr.ndim <= 1 and np.any(arr <= 0):
                raise InputError(f"gain {name} must be positive, got {value!r}")

    def as_dict(self) -> dict[str, object]:
        """{"kp": ..., "kd": ...} as plain numbers or lists (for JSON metadata)."""
        return {"kp": np.asarray(self.kp).tolist(), "kd": np.asarray(self.kd).tolist()}

    def matrices(self, dim: int) -> tuple[FloatArray, FloatArray]:
        """(Kp, Kd) as (dim, dim) matrices."""
        return _gain_matrix("gain kp", self.kp, dim), _gain_matrix("gain kd", self.kd, dim)


@dataclass(frozen=True)
class ControlOutput:
    """What the controller computed at one sample.

    Attributes:
        tau: joint torques (right wheel, left wheel, arm joints) [N m] (or [N] for prismatic joints).
        u: commanded nudot, (n_nu,).
        v_cmd: commanded output acceleration of eq. (23) [m/s^2].
        outputs: the output state the law used.
        sigma_min: smallest singular value of Phi.
        damped: whether damped least squares was used.
    """

    tau: FloatArray
    u: FloatArray
    v_cmd: FloatArray
    outputs: OutputState
    sigma_min: float
    damped: bool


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
        self.weight_inv = None if weight is None else np.linalg.inv(_gain_matrix("weight", weight, n_nu))
        self.damping_threshold = finite_float("damping_threshold", damping_threshold, nonnegative=True)

    def solve_decoupling(self, phi: FloatArray, w: FloatArray) -> tuple[FloatArray, float, bool]:
        """u = Phi^+ w (see the module docstring); returns (u, sigma_min, damped).

        ``w`` may be (m,) or (m, k): k right-hand sides share one factorization.
        """
        sigma_min = _linalg.smallest_singular_value(phi)
        if not np.isfinite(sigma_min):
            raise SingularityError("the decoupling matrix Phi is not finite (has the state diverged?)", value=sigma_min)
        eps = self.damping_threshold
        if sigma_min == 0.0 and eps == 0.0:
            raise SingularityError("the decoupling matrix Phi is singular", value=sigma_min)
        wi = self.weight_inv
        pw = phi if wi is None else phi @ wi
        if sigma_min < eps:
            lam2 = eps * eps * (1.0 - (sigma_min / eps) ** 2)
            u = pw.T @ np.linalg.solve(pw @ phi.T + lam2 * np.eye(phi.shape[0]), w)
            return u, sigma_min, True
        if phi.shape[0] == phi.shape[1] and wi is None:
            return _linalg.solve(phi, w), sigma_min, False
        return pw.T @ np.linalg.solve(pw @ phi.T, w), sigma_min, False

    def compute(
        self, q: FloatArray, nu: FloatArray, y_des: FloatArray, yd_des: FloatArray, ydd_des: FloatArray
    ) -> ControlOutput:
        """Torques for state (q, nu) of the controller's model and the desired output trajectory sample."""
        v = self.dynamics.S @ nu
        out = self.outputs.evaluate(q, v)
        v_cmd = ydd_des + self.kd @ (yd_des - out.y_dot) + self.kp @ (y_des - out.y)
        u, sigma_min, damped = self.solve_decoupling(out.phi, v_cmd - out.phi_dot_nu)
        tau = self.dynamics.linearizing_torque(q, nu, u)
        return ControlOutput(tau=tau, u=u, v_cmd=v_cmd, outputs=out, sigma_min=sigma_min, damped=damped)
