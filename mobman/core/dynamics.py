"""Reduced dynamics of the constrained mobile manipulator and the linearizing feedback.

Pinocchio gives the unconstrained equations M(q) vdot + h(q, v) = B tau + A^T lambda
(h: Coriolis, centrifugal and gravity terms; B selects the actuated joints:
wheels and arm). With v = S nu (seed eq. 14, S constant in Pinocchio's
coordinates, see :mod:`mobman.core.constraints`) and S^T A^T = 0, the multipliers
drop out (seed eq. 15):

    H(q) nudot + S^T h(q, S nu) = tau,   H = S^T M S        (S^T B = I)

so the state-space form (seed eq. 16) is

    d/dt (q, nu) = (S nu, f2 + H^-1 tau),   f2 = -H^-1 S^T (M Sdot nu + h)

and the feedback tau = H (u - f2) (eq. 18) gives nudot = u (eq. 17).

Two modes:

* ``"full"`` (default): one coupled model of platform and arm; inputs are the
  wheel torques and the arm joint torques.
* ``"paper"``: the seed's model: the arm's inertia is dropped (its links are
  massless), inputs are the two wheel torques; the arm is moved kinematically.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from mobman import _linalg
from mobman._types import FloatArray
from mobman.core.constraints import RollingConstraints
from mobman.core.model import MobileManipulator
from mobman.errors import InputError, ModelError, SingularityError

_dposv = lapack.dposv  # x with A x = b for symmetric positive definite A; returns (factor, x, info)

Mode = Literal["full", "paper"]
MODES: tuple[str, ...] = ("full", "paper")


@dataclass(frozen=True)
class ReducedTerms:
    """The reduced dynamics at one state (seed eq. 15-16).

    Attributes:
        H: S^T M S, (n_nu, n_nu), symmetric positive definite.
        bias: S^T (M Sdot nu + h), (n_nu,) [N m]: what the torques must cancel.
        f2: -H^-1 bias, (n_nu,): the drift of nu with zero torque.
    """

    H: FloatArray
    bias: FloatArray
    f2: FloatArray


class ReducedDynamics:
    """Reduced dynamics of a :class:`MobileManipulator` in ``"full"`` or ``"paper"`` mode.

    In ``"paper"`` mode the dynamics are those of ``robot.platform_only()``;
    ``q``, ``v``, ``nu`` then refer to that model (nu = the two wheel rates).
    """

    def __init__(self, robot: MobileManipulator, mode: Mode = "full"):
        if mode not in MODES:
            raise InputError(f"mode must be one of {MODES}, got {mode!r}")
        self.mode: Mode = mode
        self.robot = robot if mode == "full" else robot.platform_only()
        self.constraints = RollingConstraints(self.robot)
        self.S = self.constraints.S
        self._st = np.ascontiguousarray(self.S.T)
        self._data: Any = self.robot.create_data()
        self._lower = np.tril_indices(self.robot.nv, -1)
        # Pinocchio 3 fills the upper triangle of M only, Pinocchio 4 all of it: symmetrize only if needed
        m_rand = pin.crba(
            self.robot.model,
            self._data,
            pin.randomConfiguration(self.robot.model, -np.ones(self.robot.nq), np.ones(self.robot.nq)),
        )
        self._crba_is_symmetric = bool(np.array_equal(m_rand, m_rand.T))
        self._check_inertia()

    def _check_inertia(self) -> None:
        """Refuse a model whose reduced inertia H is singular (a driven joint that moves no mass)."""
        robot = self.robot
        q = pin.neutral(robot.model)
        big_h = self.reduced_inertia(q)
        eig = np.linalg.eigvalsh(big_h)
        if eig.min() > 1e-12 * max(eig.max(), 1.0):
            return
        names = robot.nu_joint_names
        weak = [names[i] for i in range(len(names)) if big_h[i, i] <= 1e-12 * max(eig.max(), 1.0)]
        raise ModelError(
            f"the reduced mass matrix H = S^T M S of {robot.name} is singular (smallest eigenvalue {eig.min():.3g}): "
            f"joint(s) {weak or names} move no mass or inertia; give their links an <inertial>"
        )

    @property
    def model(self) -> pin.Model:
        """The robot's Pinocchio model (``robot.model``)."""
        return self.robot.model

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """M(q), (nv, nv), symmetric (a new array: Pinocchio's bindings return a copy of data.M)."""
        m: FloatArray = pin.crba(self.robot.model, self._data, q)
        if not self._crba_is_symmetric:
            m[self._lower] = m.T[self._lower]
        return m

    def nonlinear_effects(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """h(q, v) = C(q, v) v + g(q), (nv,) [N, N m]."""
        return pin.nonLinearEffects(self.robot.model, self._data, q, v).copy()

    def reduced_inertia(self, q: FloatArray) -> FloatArray:
        """H = S^T M(q) S (seed eq. 15), (n_nu, n_nu), symmetric positive definite [kg m^2, kg m, kg]."""
        big_h: FloatArray = self._st.dot(self.mass_matrix(q)).dot(self.S)
        return big_h

    def inertia_and_bias(self, q: FloatArray, nu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(H, S^T (M Sdot nu + h)) at (q, nu); Sdot nu = 0 in Pinocchio's coordinates."""
        m, data, st = self.robot.model, self._data, self._st
        bias: FloatArray = st.dot(pin.nonLinearEffects(m, data, q, self.S.dot(nu)))
        return self.reduced_inertia(q), bias

    def terms(self, q: FloatArray, nu: FloatArray) -> ReducedTerms:
        """H, S^T(M Sdot nu + h) and f2 at (q, nu) (seed eq. 15-16)."""
        big_h, bias = self.inertia_and_bias(q, nu)
        try:
            f2 = -_linalg.solve(big_h, bias)
        except np.linalg.LinAlgError:
            raise SingularityError("the reduced mass matrix H = S^T M S is singular", value=0.0) from None
        return ReducedTerms(H=big_h, bias=bias, f2=f2)

    def acceleration(self, q: FloatArray, nu: FloatArray, tau: FloatArray) -> FloatArray:
        """nudot = f2 + H^-1 tau (seed eq. 16) for torques ``tau`` (wheels right, left, then arm) [N m].

        H is symmetric positive definite: solved by Cholesky (LAPACK ``dposv``, no NumPy wrapper).
        """
        return self.acceleration_at(q, self.S.dot(nu), tau)

    def acceleration_at(self, q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
        """:meth:`acceleration` given v = S nu (for integrators that need v anyway)."""
        m, data, st = self.robot.model, self._data, self._st
        rhs = tau - st.dot(pin.nonLinearEffects(m, data, q, v))
        _, x, info = _dposv(self.reduced_inertia(q), rhs, overwrite_a=1, overwrite_b=1)
        if info != 0:
            raise SingularityError("the reduced mass matrix H = S^T M S is not positive definite", value=0.0)
        nudot: FloatArray = x
        return nudot

    def linearizing_torque(self, q: FloatArray, nu: FloatArray, u: FloatArray) -> FloatArray:
        """tau = H (u - f2) (seed eq. 18), which makes nudot = u (eq. 17).

        Computed as tau = H u + S^T h = S^T (M S u + h(q, S nu)) = S^T rnea(q, S nu, S u): one
        recursive Newton-Euler pass instead of M, h and the products (exact because Sdot = 0).
        """
        return self.linearizing_torque_at(q, self.S.dot(nu), u)

    def linearizing_torque_at(self, q: FloatArray, v: FloatArray, u: FloatArray) -> FloatArray:
        """:meth:`linearizing_torque` given v = S nu."""
        tau: FloatArray = self._st.dot(pin.rnea(self.robot.model, self._data, q, v, self.S.dot(u)))
        return tau

    def kinetic_energy(self, q: FloatArray, nu: FloatArray) -> float:
        """1/2 nu^T H nu [J], computed by Pinocchio from v = S nu."""
        return float(pin.computeKineticEnergy(self.robot.model, self._data, q, self.S @ nu))
