"""The seed's own closed-form model of the platform, in the seed's coordinates q = (xc, yc, phi, theta_r, theta_l).

It is built from the platform's parameters (seed eq. 7, 13 and the basis S after eq. 13).

These are the formulas as the seed prints them (``printed_*``) and as they are consistent with
(xc, yc) = Pc and real wheel bodies (``consistent_*``); see the erratum in
:mod:`mobman.core.paper_coordinates`. mobman's models come from Pinocchio, never from these: they
serve to compare the two, in tests and notebooks.
"""

from __future__ import annotations

import numpy as np

from mobman._types import FloatArray
from mobman.core.model import MobileManipulator
from mobman.description.parameters import PlatformParameters


def constraint_matrix(p: PlatformParameters, q_paper: FloatArray) -> FloatArray:
    """A(q) of seed eq. (7), (3, 5), rows (lateral, right rolling, left rolling)."""
    c, s = np.cos(q_paper[2]), np.sin(q_paper[2])
    return np.array(
        [
            [-s, c, -p.d, 0.0, 0.0],
            [-c, -s, -p.b, p.r, 0.0],
            [-c, -s, p.b, 0.0, p.r],
        ]
    )


def null_space_basis(p: PlatformParameters, q_paper: FloatArray) -> FloatArray:
    """S(q) of the seed (after eq. 13), (5, 2), columns (theta_r_dot, theta_l_dot)."""
    c, s, k = np.cos(q_paper[2]), np.sin(q_paper[2]), p.c
    b, d = p.b, p.d
    return np.array(
        [
            [k * (b * c - d * s), k * (b * c + d * s)],
            [k * (b * s + d * c), k * (b * s - d * c)],
            [k, -k],
            [1.0, 0.0],
            [0.0, 1.0],
        ]
    )


def null_space_drift(p: PlatformParameters, q_paper: FloatArray, nu: FloatArray) -> FloatArray:
    """Sdot(q, nu) nu, (5,): S depends on phi only, so Sdot = dS/dphi * phidot, phidot = c (nu_r - nu_l)."""
    c, s, k = np.cos(q_paper[2]), np.sin(q_paper[2]), p.c
    b, d = p.b, p.d
    phid = k * (nu[0] - nu[1])
    ds = np.array(
        [
            [k * (-b * s - d * c), k * (-b * s + d * c)],
            [k * (b * c - d * s), k * (b * c + d * s)],
        ]
    )
    out = np.zeros(5)
    out[:2] = phid * (ds @ nu[:2])
    return out


def consistent_mass_matrix(p: PlatformParameters, q_paper: FloatArray) -> FloatArray:
    """The physically consistent M(q) with (xc, yc) = Pc (the erratum of docs/model.md), (5, 5)."""
    c, s = np.cos(q_paper[2]), np.sin(q_paper[2])
    m, k = p.total_mass, 2.0 * p.m_w * p.d
    return np.array(
        [
            [m, 0.0, k * s, 0.0, 0.0],
            [0.0, m, -k * c, 0.0, 0.0],
            [k * s, -k * c, p.yaw_inertia_about_pc, 0.0, 0.0],
            [0.0, 0.0, 0.0, p.I_w, 0.0],
            [0.0, 0.0, 0.0, 0.0, p.I_w],
        ]
    )


def consistent_velocity_terms(p: PlatformParameters, q_paper: FloatArray, qdot_paper: FloatArray) -> FloatArray:
    """V(q, qdot) matching :func:`consistent_mass_matrix`, (5,) [N, N m]."""
    c, s, phid = np.cos(q_paper[2]), np.sin(q_paper[2]), qdot_paper[2]
    k = 2.0 * p.m_w * p.d * phid**2
    return np.array([k * c, k * s, 0.0, 0.0, 0.0])


def printed_mass_matrix(p: PlatformParameters, q_paper: FloatArray) -> FloatArray:
    """M(q) exactly as printed in seed eq. (13) (not self-consistent for d != 0), (5, 5)."""
    c, s = np.cos(q_paper[2]), np.sin(q_paper[2])
    m, k = p.total_mass, p.m_c * p.d
    return np.array(
        [
            [m, 0.0, -k * s, 0.0, 0.0],
            [0.0, m, k * c, 0.0, 0.0],
            [-k * s, k * c, p.yaw_inertia_about_pc, 0.0, 0.0],
            [0.0, 0.0, 0.0, p.I_w, 0.0],
            [0.0, 0.0, 0.0, 0.0, p.I_w],
        ]
    )


def printed_velocity_terms(p: PlatformParameters, q_paper: FloatArray, qdot_paper: FloatArray) -> FloatArray:
    """V(q, qdot) exactly as printed in seed eq. (13), (5,)."""
    c, s, phid = np.cos(q_paper[2]), np.sin(q_paper[2]), qdot_paper[2]
    k = -p.m_c * p.d * phid**2
    return np.array([k * c, k * s, 0.0, 0.0, 0.0])


def printed_reduced_inertia_error(p: PlatformParameters) -> FloatArray:
    """S^T M_printed S - S^T M_consistent S = (m d^2 r^2 / (2 b^2)) [[1, -1], [-1, 1]], (2, 2)."""
    k = p.total_mass * p.d**2 * p.r**2 / (2.0 * p.b**2)
    return k * np.array([[1.0, -1.0], [-1.0, 1.0]])


def holonomic_combination(p_or_c: PlatformParameters | float, q_paper: FloatArray) -> float:
    """phi - c (theta_r - theta_l) [rad]: constant along every motion (the holonomic row of eq. 7)."""
    c = p_or_c.c if isinstance(p_or_c, PlatformParameters) else float(p_or_c)
    return float(q_paper[2] - c * (q_paper[3] - q_paper[4]))


def platform_parameters(robot: MobileManipulator) -> dict[str, float]:
    """The seed's platform parameters read off a robot's Pinocchio model (arm excluded).

    Returns m_c, m_w, r, b, d, I_c (yaw, about Pc), I_w (about the axle),
    I_m (about a diameter, i.e. the vertical) [kg, m, kg m^2]. For the paper
    robot these are the values of its :class:`PlatformParameters`.
    """
    import pinocchio as pin

    m = robot.model
    body = m.inertias[1]
    wheel = m.inertias[m.getJointId(robot.drive.right_joint)]
    data = m.createData()
    pin.forwardKinematics(m, data, pin.neutral(m))
    rot = data.oMi[m.getJointId(robot.drive.right_joint)].rotation
    inertia_platform = rot @ wheel.inertia @ rot.T  # wheel inertia about its centre, platform axes
    return {
        "m_c": float(body.mass),
        "m_w": float(wheel.mass),
        "r": robot.drive.wheel_radius_m,
        "b": robot.drive.half_track_m,
        "d": float(robot.platform_com_m[0] - robot.drive.axle_midpoint_m[0]),
        "I_c": float(body.inertia[2, 2]),
        "I_w": float(inertia_platform[1, 1]),
        "I_m": float(inertia_platform[2, 2]),
    }
