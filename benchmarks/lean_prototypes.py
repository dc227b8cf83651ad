"""Prototypes of leaner control laws, to size the optimizations suggested in benchmarks/README.md.

These are *not* mobman code and nothing in mobman uses them: they compute the
same torques as ``LinearizingController.compute`` / ``WholeBodyController.compute``
(checked by :func:`max_torque_gap`) with fewer Pinocchio passes and fewer
temporary arrays, so the benchmark can report what each suggestion saves.

Ideas they implement:

* ``tau = H u + S^T h = S^T (M S u + h) = S^T rnea(q, S nu, S u)``: one RNEA
  pass replaces crba, the symmetrization of M, nonLinearEffects and S^T M S
  (exact because Sdot nu = 0 in Pinocchio's coordinates, see mobman.constraints);
* ``computeJointJacobians(model, data)`` after ``forwardKinematics``: no second
  kinematic pass; ``getFrameJacobian`` updates the frame's placement itself;
* one SVD of Phi gives sigma_min, the least-norm solution and the null-space
  projector, instead of SVD + solve for the task and SVD + solve again for the
  null-space correction;
* paper mode in closed form: the platform-only H = S^T M S is constant and
  S^T h is a quadratic form in nu (planar motion, no gravity work), and the
  reference point's kinematics are a rotation of the platform velocity; no
  Pinocchio call at run time.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin
from bench_cases import LawCase, output_model

from mobman import _linalg
from mobman.model import FloatArray
from mobman.paths import PathSample

LWA = pin.LOCAL_WORLD_ALIGNED


class LeanLinearizing:
    """Paper-mode law with rnea for the torque and one kinematic pass (same torques as compute())."""

    def __init__(self, case: LawCase):
        law = case.controller
        self.S = law.dynamics.S
        self.model, self.fids = output_model(law.dynamics.robot.model, law.outputs.outputs)
        self.data = self.model.createData()
        self.zeros = np.zeros(self.model.nv)
        self.kp, self.kd = law.kp, law.kd
        self.dims = [o.dims for o in law.outputs.outputs]

    def compute(
        self, q: FloatArray, nu: FloatArray, y_des: FloatArray, yd_des: FloatArray, ydd_des: FloatArray
    ) -> FloatArray:
        m, d, s = self.model, self.data, self.S
        v = s @ nu
        pin.forwardKinematics(m, d, q, v, self.zeros)
        pin.computeJointJacobians(m, d)
        fid, k = self.fids[0], self.dims[0]
        jac = pin.getFrameJacobian(m, d, fid, LWA)[:k]
        acc = pin.getFrameClassicalAcceleration(m, d, fid, LWA).linear[:k]
        y = d.oMf[fid].translation[:k]
        phi = jac @ s
        w = ydd_des + self.kd @ (yd_des - phi @ nu) + self.kp @ (y_des - y) - acc
        u = _linalg.solve(phi, w)
        tau: FloatArray = s.T @ pin.rnea(m, d, q, v, s @ u)
        return tau


class ClosedFormPaperMode:
    """Paper-mode law with no Pinocchio call: constant H, quadratic bias, closed-form Pr kinematics."""

    def __init__(self, case: LawCase):
        law = case.controller
        dyn = law.dynamics
        robot = dyn.robot
        q0 = pin.neutral(robot.model)
        n = robot.n_nu
        self.H, _ = dyn.inertia_and_bias(q0, np.zeros(n))
        # bias_k(nu) = nu^T T_k nu, by polarization of S^T h(S nu) (exactly quadratic: h = C(v) v here)
        eye = np.eye(n)
        b = [dyn.inertia_and_bias(q0, eye[i])[1] for i in range(n)]
        t = np.zeros((n, n, n))
        for i in range(n):
            t[:, i, i] = b[i]
            for j in range(i + 1, n):
                mixed = dyn.inertia_and_bias(q0, eye[i] + eye[j])[1] - b[i] - b[j]
                t[:, i, j] = t[:, j, i] = 0.5 * mixed
        g = dyn.constraints.base_from_wheels  # (forward, lateral, yaw) per wheel rate
        ax, ay, _ = law.outputs.outputs[0].offset_m
        # Pr velocity in the platform frame per unit wheel rate: (vx - w ay, vy + w ax)
        self.local_phi = np.array([g[0] - ay * g[2], g[1] + ax * g[2]])
        if n != 2 or law.outputs.dim != 2:
            raise ValueError("the closed form is written for two wheels and one planar output")
        self.lp = self.local_phi.tolist()
        self.g_yaw0, self.g_yaw1 = float(g[2, 0]), float(g[2, 1])
        self.offset = (float(ax), float(ay))
        self.kp_t, self.kd_t = law.kp.tolist(), law.kd.tolist()
        self.h_t = self.H.tolist()
        self.T = t.tolist()

    def compute(
        self, q: FloatArray, nu: FloatArray, y_des: FloatArray, yd_des: FloatArray, ydd_des: FloatArray
    ) -> FloatArray:
        # plain floats: for two inputs, NumPy's per-call overhead would dominate
        x, yy, c, s = float(q[0]), float(q[1]), float(q[2]), float(q[3])
        n0, n1 = float(nu[0]), float(nu[1])
        ax, ay = self.offset
        (l00, l01), (l10, l11) = self.lp
        p00, p01 = c * l00 - s * l10, c * l01 - s * l11
        p10, p11 = s * l00 + c * l10, s * l01 + c * l11
        yd0, yd1 = p00 * n0 + p01 * n1, p10 * n0 + p11 * n1
        omega = self.g_yaw0 * n0 + self.g_yaw1 * n1
        e0, e1 = float(y_des[0]) - (x + c * ax - s * ay), float(y_des[1]) - (yy + s * ax + c * ay)
        (kp00, kp01), (kp10, kp11) = self.kp_t
        (kd00, kd01), (kd10, kd11) = self.kd_t
        ed0, ed1 = float(yd_des[0]) - yd0, float(yd_des[1]) - yd1
        w0 = float(ydd_des[0]) + kd00 * ed0 + kd01 * ed1 + kp00 * e0 + kp01 * e1 + omega * yd1
        w1 = float(ydd_des[1]) + kd10 * ed0 + kd11 * ed1 + kp10 * e0 + kp11 * e1 - omega * yd0
        det = p00 * p11 - p01 * p10
        if det == 0.0:
            raise ZeroDivisionError("singular Phi")
        u0, u1 = (p11 * w0 - p01 * w1) / det, (p00 * w1 - p10 * w0) / det
        (h00, h01), (h10, h11) = self.h_t
        t = self.T
        q00, q01, q11 = n0 * n0, n0 * n1, n1 * n1
        return np.array(
            [
                h00 * u0 + h01 * u1 + t[0][0][0] * q00 + 2.0 * t[0][0][1] * q01 + t[0][1][1] * q11,
                h10 * u0 + h11 * u1 + t[1][0][0] * q00 + 2.0 * t[1][0][1] * q01 + t[1][1][1] * q11,
            ]
        )


class LeanWholeBody:
    """Full-mode law with one kinematic pass, one SVD and rnea (same torques as compute(), compensation full)."""

    def __init__(self, case: LawCase):
        wb = case.controller
        self.S = wb.dynamics.S
        self.model, self.fids = output_model(wb.dynamics.robot.model, wb.outputs.outputs)
        self.data = self.model.createData()
        self.zeros = np.zeros(self.model.nv)
        self.d = wb.dims
        self.kp_e, self.kd_e, self.kp_r, self.kd_r = wb.kp_e, wb.kd_e, wb.kp_r, wb.kd_r
        self.redundant = wb.redundant
        self.arm_v = wb.robot.arm_v_indices
        self.pref = wb.preferred_arm_q
        self.posture = (wb.gains.posture_kp, wb.gains.posture_kd)
        self.threshold = 1e-6
        self.m_out = wb.outputs.dim
        self.jac = np.empty((self.m_out, self.model.nv))
        self.y = np.empty(self.m_out)
        self.acc = np.empty(self.m_out)

    def compute(self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray) -> FloatArray:
        m, dt, s, d = self.model, self.data, self.S, self.d
        v = s @ nu
        pin.forwardKinematics(m, dt, q, v, self.zeros)
        pin.computeJointJacobians(m, dt)
        for fid, (a, b) in zip(self.fids, ((0, d), (d, d + 2))):
            self.jac[a:b] = pin.getFrameJacobian(m, dt, fid, LWA)[: b - a]
            self.y[a:b] = dt.oMf[fid].translation[: b - a]
            self.acc[a:b] = pin.getFrameClassicalAcceleration(m, dt, fid, LWA).linear[: b - a]
        phi = self.jac @ s
        yd = phi @ nu
        y_e, yd_e, y_r, yd_r = self.y[:d], yd[:d], self.y[d:], yd[d:]
        a_e = target.acceleration + self.kd_e @ (target.velocity - yd_e) + self.kp_e @ (target.position - y_e)
        a_r = a_e[:2] + self.kd_r @ (yd_e[:2] - yd_r) + self.kp_r @ (y_e[:2] - y_r)
        w = np.concatenate([a_e, a_r]) - self.acc
        uu, sv, vt = np.linalg.svd(phi, full_matrices=False)
        if sv[-1] < self.threshold:  # the damped branch is left to mobman's code; not met in these runs
            raise ValueError("near-singular Phi: not handled by the prototype")
        u = vt.T @ ((uu.T @ w) / sv)
        if self.redundant:
            u0 = np.zeros(len(nu))
            kp, kd = self.posture
            u0[2:] = kp * (self.pref - coords[self.arm_v]) - kd * nu[2:]
            u = u + u0 - vt.T @ (vt @ u0)
        tau: FloatArray = s.T @ pin.rnea(m, dt, q, v, s @ u)
        return tau


def prototypes(case: LawCase) -> dict[str, Any]:
    """The prototypes that apply to ``case``, by label."""
    if case.name == "paper_mode":
        return {
            "rnea + one kinematic pass": LeanLinearizing(case).compute,
            "closed form, no Pinocchio": ClosedFormPaperMode(case).compute,
        }
    return {"rnea + one kinematic pass + one SVD": LeanWholeBody(case).compute}


def max_torque_gap(case: LawCase, fn: Any, n: int = 200) -> float:
    """Largest |tau_prototype - tau_mobman| [N m] over the first ``n`` states, relative to max |tau| + 1."""
    gap = 0.0
    for args in case.law_args[:n]:
        ref = case.law(*args).tau
        gap = max(gap, float(np.abs(fn(*args) - ref).max()) / (1.0 + float(np.abs(ref).max())))
    return gap if math.isfinite(gap) else math.inf
