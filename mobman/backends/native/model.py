"""The compiled kernels on one robot model: the RK4 plant, the output kinematics and the torque.

:class:`NativeModel` copies a robot's Pinocchio model (joint types, placements, inertias,
armature, gravity), its null-space basis S and its map from minimal coordinates to q into the
library built by :mod:`mobman.backends.native.library`, then checks the copy: M(q) and h(q, v) of the
compiled model must match Pinocchio's Python bindings at random states to 1e-10 relative (the
same algorithms on the same inputs; only rounding differs). Its methods then do in one call each
what the Python code does in many:

* :meth:`NativeModel.integrate_state`: :func:`mobman.sim.integrators.integrate_state` (the same
  classical RK4 on the stacked state (coords, nu), torques held; the reduced solve is Eigen's
  Cholesky factorization instead of LAPACK's);
* :meth:`NativeModel.outputs`: the Pinocchio part of :meth:`mobman.core.outputs.OutputMap.evaluate`
  (y, y' = J v, J, Phi = J S and Phidot nu for points fixed on bodies);
* :meth:`NativeModel.reduced_rnea`: :meth:`mobman.core.dynamics.ReducedDynamics.linearizing_torque_at`;
* :meth:`NativeModel.decoupling`: :class:`mobman.control.linearizing.DecouplingSolver` for one right-hand
  side (the same damped least-norm formula; Eigen's symmetric eigensolver instead of LAPACK's);
* :meth:`NativeModel.whole_body`: :meth:`mobman.control.whole_body.WholeBodyController.compute` with
  "full" compensation, all of the above in one call (set up by :meth:`set_whole_body_law`).

:func:`native_model` picks the backend a simulation uses (``"auto"``: compiled when it is built
and supports the model, else Python).
"""

from __future__ import annotations

import ctypes
import math
import weakref
from collections.abc import Sequence
from typing import Literal

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.backends.native import library
from mobman.core.model import MobileManipulator
from mobman.errors import BuildError, InputError, ModelError, SingularityError

Backend = Literal["auto", "native", "python"]
BACKENDS: tuple[str, ...] = ("auto", "native", "python")

# Pinocchio joint short names -> codes of kernels.cpp's JointCode (unaligned joints also pass their axis)
_JOINT_CODES = {
    "JointModelPlanar": 0,
    "JointModelRX": 1,
    "JointModelRY": 2,
    "JointModelRZ": 3,
    "JointModelRUBX": 4,
    "JointModelRUBY": 5,
    "JointModelRUBZ": 6,
    "JointModelPX": 7,
    "JointModelPY": 8,
    "JointModelPZ": 9,
    "JointModelRevoluteUnaligned": 10,
    "JointModelRevoluteUnboundedUnaligned": 11,
    "JointModelPrismaticUnaligned": 12,
}
_UNALIGNED = {10, 11, 12}
CHECK_RTOL = 1e-10  # same algorithms, same inputs: only rounding differs (measured <= 1e-15)
_N_CHECKS = 4


def _ptr(a: np.ndarray) -> int:
    return int(a.ctypes.data)


class NativeModel:
    """``robot``'s model with null-space basis ``S`` (nv, n_nu) in the compiled kernels.

    Raises:
        BuildError: the library is not built (``mobman native build``) and ``build_if_missing`` is
            False, or it cannot be built.
        ModelError: the model has a joint type the kernels do not know, or the compiled copy
            disagrees with Pinocchio.
    """

    def __init__(self, robot: MobileManipulator, S: FloatArray, *, build_if_missing: bool = False):
        self._lib = library.load(build_if_missing=build_if_missing)
        self.robot = robot
        m = robot.model
        self.nv, self.nq = int(m.nv), int(m.nq)
        self.S = np.ascontiguousarray(S, dtype=float)
        if self.S.ndim != 2 or self.S.shape[0] != self.nv:
            raise InputError(f"S must have shape ({self.nv}, n_nu), got {self.S.shape}")
        self.n_nu = self.S.shape[1]
        njoints = int(m.njoints)
        codes = np.zeros(njoints, dtype=np.int32)
        axes = np.zeros((njoints, 3))
        for j in range(1, njoints):
            name = m.joints[j].shortname()
            if name not in _JOINT_CODES:
                raise ModelError(
                    f"the native kernels do not support joint '{m.names[j]}' of type {name}; "
                    f"supported: {sorted(_JOINT_CODES)} (use backend='python')"
                )
            codes[j] = _JOINT_CODES[name]
            if codes[j] in _UNALIGNED:
                axes[j] = np.asarray(m.joints[j].extract().axis, dtype=float)
        parents = np.asarray(list(m.parents), dtype=np.int32)
        placements = np.ascontiguousarray([m.jointPlacements[j].homogeneous for j in range(njoints)], dtype=float)
        inertias = np.zeros((njoints, 10))
        for j in range(njoints):
            body = m.inertias[j]
            rot = np.asarray(body.inertia)
            inertias[j] = [body.mass, *body.lever, rot[0, 0], rot[0, 1], rot[1, 1], rot[0, 2], rot[1, 2], rot[2, 2]]
        gravity = np.ascontiguousarray(m.gravity.linear, dtype=float)
        armature = np.ascontiguousarray(m.armature, dtype=float)
        angle_v = np.ascontiguousarray(robot._angle_v, dtype=np.int32)
        q_from = np.ascontiguousarray(robot._q_from, dtype=np.int32)
        handle = self._lib.mm_robot_new(
            njoints, _ptr(codes), _ptr(parents), _ptr(placements), _ptr(inertias), _ptr(axes), _ptr(gravity),
            _ptr(armature), self.nv, _ptr(self.S), self.n_nu, _ptr(angle_v), len(angle_v), _ptr(q_from), self.nq,
        )  # fmt: skip
        if not handle:
            raise ModelError(f"the native kernels refused {robot.name}: {self._lib.mm_last_error().decode()}")
        self._handle = ctypes.c_void_p(handle)
        self._finalizer = weakref.finalize(self, self._lib.mm_robot_free, self._handle)
        # persistent buffers of the per-period calls: their addresses are taken once
        self._x, self._tau = np.empty(self.nv + self.n_nu), np.empty(self.n_nu)
        self._q, self._v = np.empty(self.nq), np.empty(self.nv)
        self._u, self._tau_out = np.empty(self.n_nu), np.empty(self.n_nu)
        self._x_ptr, self._tau_ptr = _ptr(self._x), _ptr(self._tau)
        self._q_ptr, self._v_ptr = _ptr(self._q), _ptr(self._v)
        self._u_ptr, self._tau_out_ptr = _ptr(self._u), _ptr(self._tau_out)
        self._phi_in, self._w_in = np.empty((0, self.n_nu)), np.empty(0)  # sized by decoupling()
        self._phi_ptr = self._w_ptr = self._weight_ptr = 0
        self._weight_inv: FloatArray | None = None
        self._sigma, self._damped = np.zeros(1), np.zeros(1, dtype=np.int32)
        self._sigma_ptr, self._damped_ptr = _ptr(self._sigma), _ptr(self._damped)
        lib = self._lib
        self._integrate, self._outputs, self._rnea = lib.mm_integrate, lib.mm_outputs, lib.mm_reduced_rnea
        self._decoupling = lib.mm_decoupling
        self.n_out = 0
        self._check_against_pinocchio()

    # ------------------------------------------------------------------ checks
    def terms(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(M(q), h(q, v)) of the compiled model, for checks."""
        qa, va = np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(v, dtype=float)
        if qa.shape != (self.nq,) or va.shape != (self.nv,):
            raise InputError(f"q and v must have shapes ({self.nq},) and ({self.nv},), got {qa.shape}, {va.shape}")
        mass, bias = np.empty((self.nv, self.nv)), np.empty(self.nv)
        self._lib.mm_terms(self._handle, _ptr(qa), _ptr(va), _ptr(mass), _ptr(bias))
        return mass, bias

    def _check_against_pinocchio(self) -> None:
        model = self.robot.model
        data = model.createData()
        rng = np.random.default_rng(0)
        lo, hi = -np.ones(model.nq), np.ones(model.nq)
        for _ in range(_N_CHECKS):
            q = pin.randomConfiguration(model, lo, hi)
            v = rng.normal(size=model.nv)
            mass, bias = self.terms(q, v)
            ref_m = pin.crba(model, data, q)
            ref_m = np.triu(ref_m) + np.triu(ref_m, 1).T  # Pinocchio 3 fills the upper triangle only
            ref_h = pin.nonLinearEffects(model, data, q, v)
            err = max(
                np.abs(mass - ref_m).max() / max(1.0, np.abs(ref_m).max()),
                np.abs(bias - ref_h).max() / max(1.0, np.abs(ref_h).max()),
            )
            if not err <= CHECK_RTOL:
                raise ModelError(
                    f"the native copy of {self.robot.name} disagrees with Pinocchio "
                    f"(relative error {err:.3g} in M or h > {CHECK_RTOL:g}); use backend='python'"
                )

    # ------------------------------------------------------------------ plant
    def integrate_state(self, x: FloatArray, tau: FloatArray, dt: float, substeps: int = 1) -> FloatArray:
        """The state x = (coords, nu) after ``dt`` [s] in ``substeps`` RK4 steps with ``tau`` [N m] held."""
        return self.integrate_bounded(x, tau, dt, substeps, math.inf)[0]

    def integrate_bounded(
        self, x: FloatArray, tau: FloatArray, dt: float, substeps: int, max_abs: float
    ) -> tuple[FloatArray, bool]:
        """:meth:`integrate_state` and whether every entry of the new state is finite and <= ``max_abs``."""
        self._x[:] = x
        self._tau[:] = tau
        status = self._integrate(self._handle, self._x_ptr, self._tau_ptr, dt, substeps, max_abs)
        if status == 1:
            raise SingularityError("the reduced mass matrix H = S^T M S is not positive definite", value=0.0)
        return self._x.copy(), status == 0

    def configuration(self, coords: FloatArray) -> FloatArray:
        """q for minimal coordinates ``coords`` (:meth:`MobileManipulator.configuration_unchecked`)."""
        self._v[:] = coords  # coords has nv entries: it goes in through the v buffer
        self._lib.mm_configuration(self._handle, self._v_ptr, self._q_ptr)
        return self._q.copy()

    # ------------------------------------------------------------- control law
    def set_points(self, points: Sequence[tuple[int, FloatArray, int]]) -> None:
        """The output points for :meth:`outputs`: (parent joint id, 4x4 placement in that joint's frame, dims)."""
        joints = np.array([p[0] for p in points], dtype=np.int32)
        placements = np.ascontiguousarray([p[1] for p in points], dtype=float).reshape(len(points), 16)
        dims = np.array([p[2] for p in points], dtype=np.int32)
        if self._lib.mm_set_points(self._handle, len(points), _ptr(joints), _ptr(placements), _ptr(dims)):
            raise InputError(f"bad output points: {self._lib.mm_last_error().decode()}")
        self.n_out = int(dims.sum())
        self._y, self._yd, self._acc = np.empty(self.n_out), np.empty(self.n_out), np.empty(self.n_out)
        self._jac, self._phi = np.empty((self.n_out, self.nv)), np.empty((self.n_out, self.n_nu))
        self._out_ptrs = tuple(_ptr(a) for a in (self._y, self._yd, self._jac, self._phi, self._acc))

    def outputs(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, ...]:
        """(y, y', J, Phi, Phidot nu) of the points at (q, v = S nu), new arrays."""
        self._q[:] = q
        self._v[:] = v
        self._outputs(self._handle, self._q_ptr, self._v_ptr, *self._out_ptrs)
        return self._y.copy(), self._yd.copy(), self._jac.copy(), self._phi.copy(), self._acc.copy()

    def reduced_rnea(self, q: FloatArray, v: FloatArray, u: FloatArray) -> FloatArray:
        """tau = S^T rnea(q, v, S u) [N m] (:meth:`ReducedDynamics.linearizing_torque_at`)."""
        self._q[:] = q
        self._v[:] = v
        self._u[:] = u
        self._rnea(self._handle, self._q_ptr, self._v_ptr, self._u_ptr, self._tau_out_ptr)
        return self._tau_out.copy()

    def decoupling(
        self, phi: FloatArray, w: FloatArray, weight_inv: FloatArray | None, eps: float
    ) -> tuple[FloatArray, float, bool]:
        """(u, sigma_min, damped) of :class:`mobman.control.linearizing.DecouplingSolver` for Phi (m, n_nu), w (m,)."""
        m = phi.shape[0]
        if m != self._phi_in.shape[0]:
            self._phi_in, self._w_in = np.empty((m, self.n_nu)), np.empty(m)
            self._phi_ptr, self._w_ptr = _ptr(self._phi_in), _ptr(self._w_in)
        self._phi_in[:] = phi
        self._w_in[:] = w
        if weight_inv is not None and weight_inv is not self._weight_inv:
            self._weight_inv = np.ascontiguousarray(weight_inv, dtype=float)
            self._weight_ptr = _ptr(self._weight_inv)
        status = self._decoupling(
            m, self.n_nu, self._phi_ptr, self._w_ptr, None if weight_inv is None else self._weight_ptr, eps,
            self._u_ptr, self._sigma_ptr, self._damped_ptr,
        )  # fmt: skip
        sigma = float(self._sigma[0])
        if status:
            self._raise_decoupling_status(status, sigma)
        return self._u.copy(), sigma, bool(self._damped[0])

    def set_whole_body_law(
        self,
        dims: int,
        kp: FloatArray,
        kd: FloatArray,
        posture_kp: float,
        posture_kd: float,
        preferred_arm_q: FloatArray,
        arm_coords: FloatArray,
        weight_inv: FloatArray | None,
        eps: float,
        redundant: bool,
    ) -> None:
        """The constants of :meth:`whole_body` (after :meth:`set_points` with [end effector, Pr]).

        Args:
            dims: end-effector rows (2 or 3).
            kp, kd: the stacked gains blockdiag(K_e, K_r), (dims + 2, dims + 2).
            posture_kp, posture_kd: the null-space posture gains.
            preferred_arm_q: the posture held in the null space, (n_nu - 2,).
            arm_coords: indices of the arm joints in the minimal coordinates.
            weight_inv: W^-1 of the weighted least-norm inverse, or None for W = I.
            eps: the damping threshold.
            redundant: whether the null-space term is added (n_nu > dims + 2).
        """
        m, n_arm = dims + 2, self.n_nu - 2
        # the library copies these constants: the arrays need to live only for the call
        kp_a = np.ascontiguousarray(kp, dtype=float).reshape(m, m)
        kd_a = np.ascontiguousarray(kd, dtype=float).reshape(m, m)
        pref = np.ascontiguousarray(preferred_arm_q, dtype=float).reshape(n_arm)
        arm = np.ascontiguousarray(arm_coords, dtype=np.int32).reshape(n_arm)
        wi = None if weight_inv is None else np.ascontiguousarray(weight_inv, dtype=float).reshape(self.n_nu, -1)
        if self._lib.mm_set_whole_body_law(
            self._handle, dims, _ptr(kp_a), _ptr(kd_a), float(posture_kp), float(posture_kd), _ptr(pref),
            _ptr(arm), None if wi is None else _ptr(wi), float(eps), int(redundant),
        ):  # fmt: skip
            raise InputError(f"the whole-body law cannot be set: {self._lib.mm_last_error().decode()}")
        # one input buffer [q, nu, coords, target p, v, a] and one output buffer (layouts: kernels.cpp)
        nq, nv, n_nu = self.nq, self.nv, self.n_nu
        self._law_in = np.empty(nq + n_nu + nv + 3 * dims)
        self._law_in_ptr = _ptr(self._law_in)
        self._law_in_at = np.cumsum([0, nq, n_nu, nv, dims, dims, dims]).tolist()
        at = np.cumsum([0, n_nu, n_nu, m, m, m, m, m * nv, m * n_nu, 2]).tolist()
        self._law_out = np.empty(at[-1])
        self._law_out_ptr = _ptr(self._law_out)
        self._law_out_at = at
        self._law_shapes = (m, nv, n_nu)
        self._whole_body = self._lib.mm_whole_body

    def whole_body(
        self,
        q: FloatArray,
        nu: FloatArray,
        coords: FloatArray,
        position: FloatArray,
        velocity: FloatArray,
        acceleration: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray, tuple[FloatArray, ...], float, bool]:
        """(tau, u, v_cmd, (y, y', J, Phi, Phidot nu), sigma_min, damped) of the whole-body law at
        (q, nu) (``coords``: the same state in minimal coordinates) for the end-effector target.
        The arrays are views into one new array per call."""
        buf, a = self._law_in, self._law_in_at
        buf[a[0] : a[1]] = q
        buf[a[1] : a[2]] = nu
        buf[a[2] : a[3]] = coords
        buf[a[3] : a[4]] = position
        buf[a[4] : a[5]] = velocity
        buf[a[5] : a[6]] = acceleration
        status = self._whole_body(self._handle, self._law_in_ptr, self._law_out_ptr)
        out = self._law_out.copy()  # one copy; the results are views into it
        b = self._law_out_at
        if status:
            self._raise_decoupling_status(status, float(out[b[8]]))
        m, nv, n_nu = self._law_shapes
        outputs = (
            out[b[3] : b[4]],  # y
            out[b[4] : b[5]],  # y'
            out[b[6] : b[7]].reshape(m, nv),  # J
            out[b[7] : b[8]].reshape(m, n_nu),  # Phi
            out[b[5] : b[6]],  # Phidot nu
        )
        return out[: b[1]], out[b[1] : b[2]], out[b[2] : b[3]], outputs, float(out[b[8]]), bool(out[b[8] + 1])

    @staticmethod
    def _raise_decoupling_status(status: int, sigma: float) -> None:
        """The SingularityError of :class:`mobman.control.linearizing.DecouplingSolver` for a kernel's status."""
        if status == 1:
            raise SingularityError("the decoupling matrix Phi is not finite (has the state diverged?)", value=math.nan)
        if status in (2, 4):
            raise SingularityError("the decoupling matrix Phi is singular", value=sigma)
        if status == 5:
            raise InputError("the whole-body law is not set (set_whole_body_law)")
        raise SingularityError("the decoupling matrix Phi could not be factorized", value=math.nan)


def native_model(robot: MobileManipulator, S: FloatArray, backend: Backend = "auto") -> NativeModel | None:
    """The compiled model for ``backend``, or None for Python.

    ``"auto"`` takes the compiled kernels when they are already built and support the model (no
    compilation is started); ``"native"`` builds them if needed and raises when that is
    impossible; ``"python"`` returns None.
    """
    if backend not in BACKENDS:
        raise InputError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "python":
        return None
    try:
        return NativeModel(robot, S, build_if_missing=backend == "native")
    except (BuildError, ModelError):
        if backend == "native":
            raise
    return None
