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

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import lapack

from mobman import _linalg
from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.backends.native.model import NativeModel
from mobman.core.dynamics import ReducedDynamics
from mobman.core.outputs import OutputMap, OutputState
from mobman.errors import InputError, SingularityError

_dsyev = lapack.dsyev  # eigenvalues (ascending) [and eigenvectors] of a symmetric matrix: (w, v, info)
_dgesv = lapack.dgesv  # LU solve: (lu, piv, x, info)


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


class ControlOutput(NamedTuple):
    """What the controller computed at one sample (a named tuple: built once per control period).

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


def damping(sigma_min: float, eps: float) -> float:
    """lambda^2 = eps^2 (1 - (sigma / eps)^2) of the damped least squares (module docstring), for sigma < eps."""
    return eps * eps * (1.0 - (sigma_min / eps) ** 2)


class DecouplingSolver:
    """u = Phi^+ w: the weighted least-norm inverse of the decoupling matrix with smooth damping
    (see the module docstring), and the smallest singular value sigma of Phi.

    Square Phi (W = I): LU (LAPACK ``dgesv``). Otherwise the symmetric positive semi-definite
    G = Phi W^-1 Phi^T is diagonalized once (LAPACK ``dsyev``): G = Q diag(g) Q^T, and
    u = W^-1 Phi^T Q diag(1 / (g + lambda^2)) Q^T w covers the plain and the damped solution alike.
    sigma^2 is the smallest eigenvalue of Phi Phi^T; taking its square root loses no accuracy where
    sigma matters (at sigma = eps = 0.01 its relative error is ~1e-16 |Phi|^2 / eps^2 < 1e-11).
    LAPACK is called directly: NumPy's ``linalg`` wrappers cost more than the flops of these
    2 x 2 to 6 x 10 problems.

    Args:
        n_inputs: number of inputs (columns of Phi).
        weight: W, (n_inputs, n_inputs) SPD; default identity.
        damping_threshold: eps (0 turns damping off).
        native: the compiled kernels (:class:`mobman.backends.native.NativeModel` with ``n_inputs`` inputs):
            one right-hand side is then solved there, by the same formulas.
    """

    def __init__(
        self,
        n_inputs: int,
        *,
        weight: ArrayLike | None = None,
        damping_threshold: float = 1e-2,
        native: NativeModel | None = None,
    ):
        self.weight_inv = None if weight is None else np.linalg.inv(_gain_matrix("weight", weight, n_inputs))
        self.damping_threshold = finite_float("damping_threshold", damping_threshold, nonnegative=True)
        if native is not None and native.n_nu != n_inputs:
            raise InputError(f"the native model has {native.n_nu} inputs, the solver {n_inputs}")
        self.native = native

    def __call__(self, phi: FloatArray, w: FloatArray) -> tuple[FloatArray, float, bool]:
        """(u, sigma_min, damped) for Phi, (m, n), and ``w``, (m,) or (m, k) (k right-hand sides)."""
        if self.native is not None and w.ndim == 1:
            return self.native.decoupling(phi, w, self.weight_inv, self.damping_threshold)
        m, n = phi.shape
        wi = self.weight_inv
        if m == n == 2 and wi is None:
            return self._solve_2x2(phi, w)
        pw = phi if wi is None else phi.dot(wi)
        g = pw.dot(phi.T)
        square = m == n and wi is None
        evals, evecs, info = _dsyev(g, compute_v=0 if square else 1)
        if not math.isfinite(float(evals.sum())):  # LAPACK passes NaN and inf through as NaN
            raise SingularityError("the decoupling matrix Phi is not finite (has the state diverged?)", value=math.nan)
        if info != 0:
            raise SingularityError("the decoupling matrix Phi could not be factorized", value=math.nan)
        if wi is not None:
            evals_phi, _, info = _dsyev(phi.dot(phi.T), compute_v=0)
            if info != 0:
                raise SingularityError("the decoupling matrix Phi could not be factorized", value=math.nan)
            sigma_min = math.sqrt(max(float(evals_phi[0]), 0.0))
        else:
            sigma_min = math.sqrt(max(float(evals[0]), 0.0))
        self._refuse_singular(sigma_min)
        eps = self.damping_threshold
        damped = sigma_min < eps
        if square and not damped:
            _, _, x, info = _dgesv(phi, w)
            if info != 0:
                raise SingularityError("the decoupling matrix Phi is singular", value=sigma_min)
            return x, sigma_min, False
        if square:
            evals, evecs, _ = _dsyev(g)
        if damped:
            evals = evals + damping(sigma_min, eps)
        z = evecs.T.dot(w)
        z /= evals if z.ndim == 1 else evals[:, None]
        u: FloatArray = pw.T.dot(evecs.dot(z))
        return u, sigma_min, damped

    def _solve_2x2(self, phi: FloatArray, w: FloatArray) -> tuple[FloatArray, float, bool]:
        sigma_min = _linalg.smallest_singular_value(phi)
        if not math.isfinite(sigma_min):
            raise SingularityError("the decoupling matrix Phi is not finite (has the state diverged?)", value=sigma_min)
        self._refuse_singular(sigma_min)
        eps = self.damping_threshold
        if sigma_min < eps:
            lam2 = damping(sigma_min, eps)
            return phi.T @ np.linalg.solve(phi @ phi.T + lam2 * np.eye(2), w), sigma_min, True
        return _linalg.solve(phi, w), sigma_min, False

    def _refuse_singular(self, sigma_min: float) -> None:
        """An exactly singular Phi is an error only without damping."""
        if sigma_min == 0.0 and self.damping_threshold == 0.0:
            raise SingularityError("the decoupling matrix Phi is singular", value=sigma_min)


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
        v_cmd = ydd_des + self.kd @ (yd_des - out.y_dot) + self.kp @ (y_des - out.y)
        u, sigma_min, damped = self.solve_decoupling(out.phi, v_cmd - out.phi_dot_nu)
        tau = self.dynamics.linearizing_torque(q, nu, u)
        return ControlOutput(tau=tau, u=u, v_cmd=v_cmd, outputs=out, sigma_min=sigma_min, damped=damped)
