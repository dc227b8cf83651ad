"""The compiled kernels on one robot model: the RK4 plant, the output kinematics and the torque.

:class:`NativeModel` copies a robot's Pinocchio model (joint types, placements, inertias,
armature, gravity), its null-space basis S and its map from minimal coordinates to q into the
extension module built by :mod:`mobman.backends.native.library`, then checks the copy: M(q) and h(q, v) of the
compiled model must match Pinocchio's Python bindings at random states to 1e-10 relative (the
same algorithms on the same inputs; only rounding differs). Its methods then do in one call each
what the Python code does in many:

* :meth:`NativeModel.integrate_state`: :func:`mobman.sim.integrators.integrate_state` (the same
  classical RK4 on the stacked state (coords, nu), torques held; the reduced solve is Eigen's
  Cholesky factorization instead of LAPACK's);
* :meth:`NativeModel.outputs`: the Pinocchio part of :meth:`mobman.core.outputs.OutputMap.evaluate`
  (y, y' = J v, J, Phi = J S and Phidot nu for points fixed on bodies);
* :meth:`NativeModel.reduced_rnea`: :meth:`mobman.core.dynamics.ReducedDynamics.linearizing_torque_at`;
* :meth:`NativeModel.decoupling`: :class:`mobman.control.decoupling.DecouplingSolver` for one right-hand
  side (the same damped least-norm formula; Eigen's symmetric eigensolver instead of LAPACK's);
* :meth:`NativeModel.whole_body`: :meth:`mobman.control.whole_body.WholeBodyController.compute` with
  "full" compensation, all of the above in one call (set up by :meth:`set_whole_body_law`);
  :meth:`NativeModel.whole_body_detoured` the same law on Pr's target moved round obstacles (C3 of
  :mod:`mobman.control.clearance`), as :class:`mobman.control.constrained.LimitedWholeBodyController` runs it.
* :meth:`NativeModel.reduced_inertia`: H = S^T M S, for the limited law's QP, and
  :meth:`NativeModel.limited_qp`: :meth:`mobman.control.constrained.LimitedInput.apply` around its QP solve;
* :meth:`NativeModel.velocity_qp`: :meth:`mobman.control.velocity_qp.LimitedVelocityLaw.compute` around its QP
  solve (the velocity law, Pr's detour, the rows' test and the QP's assembly in one call);
* :meth:`NativeModel.set_orientation`: the hand's orientation task (:mod:`mobman.core.orientation`), whose rows the
  laws then append after Pr's (:meth:`NativeModel.whole_body_oriented`, and the velocity law's
  ``Robot.velocity_law_oriented``), from the same kinematic pass.

Each method is one call of the pybind11 extension module (``kernels.cpp``, class ``Robot``): numpy
arrays go in as they are (converted only if they are not contiguous float64), the results come out as
new arrays the kernels write into, and the constants (joint codes, status codes) are the module's.

:func:`native_model` picks the backend a simulation uses (``"auto"``: compiled when it is built
and supports the model, else Python).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.backends.native import library
from mobman.core.model import MobileManipulator
from mobman.errors import BuildError, InputError, MobmanError, ModelError, SingularityError

if TYPE_CHECKING:
    from mobman.control.detour import Detour
    from mobman.core.orientation import OrientationSample, OrientationTask

Backend = Literal["auto", "native", "python"]
BACKENDS: tuple[str, ...] = ("auto", "native", "python")

#: The kernels' outputs (y, y', J, Phi, Phidot nu): the fields of :class:`mobman.core.outputs.OutputState` but the hand.
Outputs = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]
#: A law's result (tau, u, v_cmd, outputs, sigma_min, damped).
LawResult = tuple[FloatArray, FloatArray, FloatArray, Outputs, float, bool]

CHECK_RTOL = 1e-10  # same algorithms, same inputs: only rounding differs (measured <= 1e-15)
_N_CHECKS = 4


def decoupling_error(kernels: ModuleType, status: int, sigma: float) -> MobmanError:
    """The error of :class:`mobman.control.decoupling.DecouplingSolver` for a nonzero ``SolveStatus``.

    The status is that of the kernels' decoupling solve or whole-body law (``sigma``: the smallest singular value
    found).
    """
    codes = kernels.SolveStatus
    if status == int(codes.NOT_FINITE):
        return SingularityError.decoupling("not_finite")
    if status in (int(codes.SINGULAR), int(codes.LU_SINGULAR)):
        return SingularityError.decoupling("singular", sigma)
    if status == int(codes.LAW_NOT_SET):
        return InputError("the whole-body law is not set (set_whole_body_law)")
    return SingularityError.decoupling("factorization")


class NativeModel:
    """``robot``'s model with null-space basis ``S`` (nv, n_nu) in the compiled kernels.

    Raises:
        BuildError: the kernels are not built (``mobman native build``) and ``build_if_missing`` is
            False, or they cannot be built.
        ModelError: the model has a joint type the kernels do not know, or the compiled copy
            disagrees with Pinocchio.
    """

    def __init__(self, robot: MobileManipulator, S: FloatArray, *, build_if_missing: bool = False):
        kernels = library.load(build_if_missing=build_if_missing)
        self._kernels = kernels
        self.robot = robot
        m = robot.model
        self.nv, self.nq = int(m.nv), int(m.nq)
        self.S = np.ascontiguousarray(S, dtype=float)
        if self.S.ndim != 2 or self.S.shape[0] != self.nv:
            raise InputError(f"S must have shape ({self.nv}, n_nu), got {self.S.shape}")
        self.n_nu = self.S.shape[1]
        joint_codes: dict[str, int] = kernels.JOINT_CODES  # Pinocchio class name -> the kernels' JointCode
        with_axis = set(kernels.AXIS_JOINT_CODES)
        njoints = int(m.njoints)
        codes = np.zeros(njoints, dtype=np.int32)
        axes = np.zeros((njoints, 3))
        for j in range(1, njoints):
            name = m.joints[j].shortname()
            if name not in joint_codes:
                raise ModelError(
                    f"the native kernels do not support joint '{m.names[j]}' of type {name}; "
                    f"supported: {sorted(joint_codes)} (use backend='python')"
                )
            codes[j] = joint_codes[name]
            if codes[j] in with_axis:
                axes[j] = np.asarray(m.joints[j].extract().axis, dtype=float)
        placements = np.array([m.jointPlacements[j].homogeneous for j in range(njoints)], dtype=float)
        inertias = np.zeros((njoints, 10))
        for j in range(njoints):
            body = m.inertias[j]
            rot = np.asarray(body.inertia)
            inertias[j] = [body.mass, *body.lever, rot[0, 0], rot[0, 1], rot[1, 1], rot[0, 2], rot[1, 2], rot[2, 2]]
        try:
            self._robot = kernels.Robot(
                codes, np.asarray(list(m.parents), dtype=np.int32), placements, inertias, axes,
                np.asarray(m.gravity.linear, dtype=float), np.asarray(m.armature, dtype=float), self.S,
                np.asarray(robot._angle_v, dtype=np.int32), np.asarray(robot._q_from, dtype=np.int32),
                self.nq, self.nv,
            )  # fmt: skip
        except ValueError as exc:
            raise ModelError(f"the native kernels refused {robot.name}: {exc}") from None
        r = self._robot
        # bound methods of the per-period calls, looked up once
        self._integrate, self._configuration, self._outputs = r.integrate, r.configuration, r.outputs
        self._rnea, self._decoupling, self._whole_body = r.reduced_rnea, r.decoupling, r.whole_body
        self._whole_body_oriented = r.whole_body_oriented
        self._inertia = r.reduced_inertia
        self._not_spd = int(kernels.StepStatus.NOT_SPD)
        self._step_ok = int(kernels.StepStatus.OK)
        self._check_against_pinocchio()

    @property
    def n_out(self) -> int:
        """Rows of :meth:`outputs` (0 before :meth:`set_points`)."""
        return int(self._robot.n_out)

    # ------------------------------------------------------------------ checks
    def terms(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(M(q), h(q, v)) of the compiled model, for checks."""
        qa, va = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        if qa.shape != (self.nq,) or va.shape != (self.nv,):
            raise InputError(f"q and v must have shapes ({self.nq},) and ({self.nv},), got {qa.shape}, {va.shape}")
        mass, bias = self._robot.terms(qa, va)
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
        new, status = self._integrate(x, tau, dt, substeps, max_abs)
        if status == self._not_spd:
            raise SingularityError("the reduced mass matrix H = S^T M S is not positive definite", value=0.0)
        return new, status == self._step_ok

    def configuration(self, coords: FloatArray) -> FloatArray:
        """q for minimal coordinates ``coords`` (:meth:`MobileManipulator.configuration_unchecked`)."""
        return self._configuration(coords)

    # ------------------------------------------------------------- control law
    def set_points(self, points: Sequence[tuple[int, FloatArray, int]]) -> None:
        """The output points for :meth:`outputs`: (parent joint id, 4x4 placement in that joint's frame, dims).

        Setting them unsets the whole-body law (:meth:`set_whole_body_law`), which is made for its points.
        """
        joints = np.array([p[0] for p in points], dtype=np.int32)
        placements = np.array([p[1] for p in points], dtype=float).reshape(len(points), 16)
        dims = np.array([p[2] for p in points], dtype=np.int32)
        try:
            self._robot.set_points(joints, placements, dims)
        except ValueError as exc:
            raise InputError(f"bad output points: {exc}") from None

    def outputs(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, ...]:
        """(y, y', J, Phi, Phidot nu) of the points at (q, v = S nu), new arrays."""
        return self._outputs(q, v)

    def reduced_rnea(self, q: FloatArray, v: FloatArray, u: FloatArray) -> FloatArray:
        """tau = S^T rnea(q, v, S u) [N m] (:meth:`ReducedDynamics.linearizing_torque_at`)."""
        return self._rnea(q, v, u)

    def decoupling(
        self, phi: FloatArray, w: FloatArray, weight_inv: FloatArray | None, eps: float
    ) -> tuple[FloatArray, float, bool]:
        """(u, sigma_min, damped) of :class:`mobman.control.decoupling.DecouplingSolver` for Phi (m, n_nu), w (m,)."""
        status, sigma, result = self._decoupling(phi, w, weight_inv, eps)
        if status:
            raise decoupling_error(self._kernels, status, sigma)
        return result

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
        pr_feedforward: float = 1.0,
        orientation_gains: tuple[FloatArray, FloatArray] | None = None,
    ) -> None:
        """The constants of :meth:`whole_body` (after :meth:`set_points` with [end effector, Pr]).

        A law with an orientation task: after :meth:`set_orientation` too, with ``orientation_gains``.

        Args:
            dims: end-effector rows (2 or 3).
            kp: the stacked proportional gains blockdiag(Kp_e, Kp_r), (dims + 2, dims + 2).
            kd: the stacked derivative gains blockdiag(Kd_e, Kd_r), (dims + 2, dims + 2).
            posture_kp: the null-space posture's proportional gain.
            posture_kd: the null-space posture's derivative gain.
            preferred_arm_q: the posture held in the null space, (n_nu - 2,).
            arm_coords: indices of the arm joints in the minimal coordinates.
            weight_inv: W^-1 of the weighted least-norm inverse, or None for W = I.
            eps: the damping threshold.
            redundant: whether the null-space term is added (n_nu > dims + 2).
            pr_feedforward: the share of the end effector's commanded (x, y) acceleration in Pr's
                (1: as in the seed, Pr moves with the end effector; 0: the arm leads).
            orientation_gains: (Kp_o, Kd_o) of the orientation task's k rows, (k, k) each (needed with a task).
        """
        kp_o, kd_o = (None, None) if orientation_gains is None else orientation_gains
        try:  # the kernels copy these constants
            self._robot.set_whole_body_law(
                int(dims), kp, kd, float(posture_kp), float(posture_kd), preferred_arm_q,
                np.asarray(arm_coords, dtype=np.int32), weight_inv, float(eps), bool(redundant),
                float(pr_feedforward), kp_o, kd_o,
            )  # fmt: skip
        except ValueError as exc:
            raise InputError(f"the whole-body law cannot be set: {exc}") from None

    def set_orientation(self, task: OrientationTask | None) -> None:
        """The hand's orientation task on the first output point's frame, or None (none).

        ``task``: a :class:`mobman.core.orientation.OrientationTask`. The laws then append its rows after Pr's
        (:meth:`whole_body_oriented`); setting it unsets the whole-body law (:meth:`set_whole_body_law` takes the
        task's gains).
        """
        rows = 0 if task is None else task.rows
        axis = np.array((0.0, 0.0, 1.0) if task is None else task.tool_axis)
        tangent = np.eye(3)[:, :2] if task is None else task.tangent_axes()
        try:
            self._robot.set_orientation(rows, axis, np.ascontiguousarray(tangent))
        except ValueError as exc:
            raise InputError(f"the orientation task cannot be set: {exc}") from None

    def whole_body_oriented(
        self,
        q: FloatArray,
        nu: FloatArray,
        coords: FloatArray,
        position: FloatArray,
        velocity: FloatArray,
        acceleration: FloatArray,
        orientation: OrientationSample,
        detour: Any | None = None,
    ) -> tuple[LawResult, float, tuple[FloatArray, ...]]:
        """(:meth:`whole_body_detoured`'s result, |delta| [m], the hand's motion) with the orientation task's rows.

        ``orientation``: the target (R_d, omega_d, omega_d'). The outputs and v_cmd have the task's k rows after Pr's
        (y: e, y': e', Phidot nu: Phidot_o nu; v_cmd: -Kd_o e' - Kp_o e); the hand's motion is (R, omega, J_w S, J_w,
        alpha_0), the fields of :class:`mobman.core.orientation.HandMotion`.
        """
        status, sigma, result, moved, hand = self._whole_body_oriented(
            q, nu, coords, position, velocity, acceleration, *orientation, detour
        )
        if status:
            raise decoupling_error(self._kernels, status, sigma)
        return result, moved, hand

    def whole_body(
        self,
        q: FloatArray,
        nu: FloatArray,
        coords: FloatArray,
        position: FloatArray,
        velocity: FloatArray,
        acceleration: FloatArray,
    ) -> LawResult:
        """The whole-body law at (q, nu) for the end-effector target.

        Returns (tau, u, v_cmd, (y, y', J, Phi, Phidot nu), sigma_min, damped); ``coords``: the same state in minimal
        coordinates. The arrays are new on each call.
        """
        return self.whole_body_detoured(q, nu, coords, position, velocity, acceleration, None)[0]

    def detour(self, detour: Detour) -> Any:
        """The kernels' form of Pr's ``detour`` (:class:`mobman.control.detour.Detour`): shapes, R, bodies, grid."""
        shapes = np.zeros((len(detour.obstacles), 7))
        for row, obstacle in zip(shapes, detour.obstacles):
            row[1:3] = obstacle.center_m
            if hasattr(obstacle, "radius_m"):  # a disc
                row[0], row[3] = 1.0, obstacle.radius_m
            else:  # a rectangle: half sizes and yaw
                row[4:6] = 0.5 * np.asarray(obstacle.size_m, dtype=float)
                row[6] = obstacle.yaw_rad
        grid = detour.grid
        cell, arrays = 0.0, (np.zeros(0, dtype=np.int64),) * 4
        if grid is not None:
            cell, arrays = grid.cell_m, (grid.keys, grid.starts, grid.members, grid.always)
        try:
            return self._kernels.Detour(shapes, float(detour.radius_m), detour.groups.astype(np.int32), cell, *arrays)
        except ValueError as exc:
            raise InputError(f"the detour cannot be set: {exc}") from None

    def whole_body_detoured(
        self,
        q: FloatArray,
        nu: FloatArray,
        coords: FloatArray,
        position: FloatArray,
        velocity: FloatArray,
        acceleration: FloatArray,
        detour: Any | None,
    ) -> tuple[LawResult, float]:
        """(:meth:`whole_body`'s result, |delta| [m]) of the law on Pr's target moved round the obstacles of ``detour``.

        ``detour``: :meth:`detour`; C3, C4 of :mod:`mobman.control.detour`. Pr's commanded acceleration gains Kp_r
        delta + Kd_r delta' before the decoupling solve, and v_cmd is reported without it. ``detour`` None: the law on
        the unmoved target (|delta| 0).
        """
        status, sigma, result, moved = self._whole_body(q, nu, coords, position, velocity, acceleration, detour)
        if status:
            raise decoupling_error(self._kernels, status, sigma)
        return result, moved

    def limited_qp(self, constants: dict[str, Any]) -> Any:
        """The kernels' :meth:`mobman.control.constrained.LimitedInput.apply` around its QP solve.

        For the constants of :meth:`~mobman.control.constrained.LimitedInput.compiled_constants`.
        """
        try:
            return self._kernels.LimitedQp(**constants)
        except ValueError as exc:
            raise InputError(f"the limited law cannot be set: {exc}") from None

    def velocity_qp(self, constants: dict[str, Any]) -> tuple[Any, Callable[..., Any]]:
        """The kernels' :meth:`mobman.control.velocity_qp.LimitedVelocityLaw.compute` around its QP solve.

        (``VelocityQp`` for the constants of :func:`mobman.backends.native.velocity_law.velocity_qp_constants`, the
        bound ``Robot.velocity_law`` that takes it, ``Robot.velocity_law_oriented`` for constants with orientation
        rows); after :meth:`set_points` with [end effector, Pr] and :meth:`set_orientation` with the law's task.
        """
        r = self._robot
        try:
            law = r.velocity_law_oriented if constants.get("orientation_rows", 0) else r.velocity_law
            return self._kernels.VelocityQp(**constants), law
        except ValueError as exc:
            raise InputError(f"the compiled velocity law cannot be set: {exc}") from None

    def solve_error(self, status: int, sigma: float) -> MobmanError:
        """The error for a nonzero ``SolveStatus`` of a law's call (:func:`decoupling_error`)."""
        return decoupling_error(self._kernels, status, sigma)

    def reduced_inertia(self, q: FloatArray) -> FloatArray:
        """H = S^T M(q) S (:meth:`ReducedDynamics.reduced_inertia`), a new array."""
        return self._inertia(q)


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
