"""The decoupling solve u = Phi^+ w of the linearizing law (seed eq. 22), with smooth damping.

Phi^+: Phi^-1 when Phi is square. When there are more inputs than outputs,
the weighted least-norm solution u = W^-1 Phi^T (Phi W^-1 Phi^T)^-1 w, which
minimizes u^T W u among all u with Phi u = w; the default weight W = I.
Near a singularity, when the smallest singular value sigma of Phi drops below
``damping_threshold`` eps (default 0.01), the damped least-squares solution
u = W^-1 Phi^T (Phi W^-1 Phi^T + lambda^2 I)^-1 w is used, with the damping
lambda^2 = eps^2 (1 - (sigma / eps)^2) growing smoothly from 0 at sigma = eps
(so u is continuous) to eps^2 at sigma = 0. Along the weakest direction the
inverse then has gain sigma / eps^2 <= 1 / eps = 100 instead of 1 / sigma. The event is reported
as ``damped``; an exactly singular or non-finite Phi raises :class:`SingularityError`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import lapack

from mobman import _linalg
from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.control.gains import gain_matrix
from mobman.errors import SingularityError

_dsyev = lapack.dsyev  # eigenvalues (ascending) [and eigenvectors] of a symmetric matrix: (w, v, info)
_dgesv = lapack.dgesv  # LU solve: (lu, piv, x, info)


def damping(sigma_min: float, eps: float) -> float:
    """lambda^2 = eps^2 (1 - (sigma / eps)^2) of the damped least squares (module docstring), for sigma < eps."""
    return eps * eps * (1.0 - (sigma_min / eps) ** 2)


class DecouplingSolver:
    """u = Phi^+ w and the smallest singular value sigma of Phi, with smooth damping.

    Phi^+ is the weighted least-norm inverse of the decoupling matrix Phi (see the module docstring).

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
    """

    def __init__(
        self,
        n_inputs: int,
        *,
        weight: ArrayLike | None = None,
        damping_threshold: float = 1e-2,
    ):
        self.weight_inv = None if weight is None else np.linalg.inv(gain_matrix("weight", weight, n_inputs))
        self.damping_threshold = finite_float("damping_threshold", damping_threshold, nonnegative=True)

    def __call__(self, phi: FloatArray, w: FloatArray) -> tuple[FloatArray, float, bool]:
        """(u, sigma_min, damped) for Phi, (m, n), and ``w``, (m,) or (m, k) (k right-hand sides)."""
        m, n = phi.shape
        wi = self.weight_inv
        if m == n == 2 and wi is None:
            return self._solve_2x2(phi, w)
        pw = phi if wi is None else phi.dot(wi)
        g = pw.dot(phi.T)
        square = m == n and wi is None
        evals, evecs, info = _dsyev(g, compute_v=0 if square else 1)
        if not math.isfinite(float(evals.sum())):  # LAPACK passes NaN and inf through as NaN
            raise SingularityError.decoupling("not_finite")
        if info != 0:
            raise SingularityError.decoupling("factorization")
        if wi is not None:
            evals_phi, _, info = _dsyev(phi.dot(phi.T), compute_v=0)
            if info != 0:
                raise SingularityError.decoupling("factorization")
            sigma_min = math.sqrt(max(float(evals_phi[0]), 0.0))
        else:
            sigma_min = math.sqrt(max(float(evals[0]), 0.0))
        self._refuse_singular(sigma_min)
        eps = self.damping_threshold
        damped = sigma_min < eps
        if square and not damped:
            _, _, x, info = _dgesv(phi, w)
            if info != 0:
                raise SingularityError.decoupling("singular", sigma_min)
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
            raise SingularityError.decoupling("not_finite", sigma_min)
        self._refuse_singular(sigma_min)
        eps = self.damping_threshold
        if sigma_min < eps:
            lam2 = damping(sigma_min, eps)
            return phi.T @ np.linalg.solve(phi @ phi.T + lam2 * np.eye(2), w), sigma_min, True
        return _linalg.solve(phi, w), sigma_min, False

    def _refuse_singular(self, sigma_min: float) -> None:
        """An exactly singular Phi is an error only without damping."""
        if sigma_min == 0.0 and self.damping_threshold == 0.0:
            raise SingularityError.decoupling("singular", sigma_min)


def pr_input_shift(solver: DecouplingSolver, phi: FloatArray, pr_row: int, pr_shift: FloatArray) -> FloatArray:
    """The change of the input that adds ``pr_shift`` (2,) to Pr's two outputs from row ``pr_row`` of ``phi``.

    Phi^#W [0; pr_shift; 0] by ``solver``: how Pr's target moved by the detour (C3 of :mod:`mobman.control.detour`),
    or Pr put on a plan (P5 of :mod:`mobman.control.plan_tracking`), enters the law's input, the other rows' as they
    were.
    """
    shift = np.zeros(phi.shape[0])
    shift[pr_row : pr_row + 2] = pr_shift
    return solver(phi, shift)[0]
