"""The seed's coordinates q = (xc, yc, phi, theta_r, theta_l) and its closed-form model.

mobman works in Pinocchio's coordinates; this module reads them in the seed's
notation and holds the seed's formulas, so that both can be compared.

Coordinates: (xc, yc) is the platform mass centre Pc in the world [m], phi the
heading [rad], theta_r, theta_l the wheel angles [rad].

The seed's formulas hold as printed in URDF's z-up frames, with the right
wheel at y = -b: phi increases when theta_r runs faster than theta_l.

Erratum (seed eq. 13). With (xc, yc) = Pc and real wheel bodies the mass
matrix is (DESIGN.md section 2)

    M13 = +2 m_w d sin phi,  M23 = -2 m_w d cos phi,
    I = I_c + 2 m_w (d^2 + b^2) + 2 I_m          (I_c about Pc),
    V = (2 m_w d phidot^2 cos phi, 2 m_w d phidot^2 sin phi, 0, 0, 0).

The printed eq. (13) uses M13 = -m_c d sin phi, M23 = m_c d cos phi and
V = -m_c d phidot^2 (cos phi, sin phi, 0, 0, 0), which belong to the
convention with the origin at P0, whose yaw inertia is
I_c + m_c d^2 + 2 m_w b^2 + 2 I_m. Mixing the two overstates the reduced
inertia by (m d^2 r^2 / (2 b^2)) [[1, -1], [-1, 1]], m = m_c + 2 m_w
(:func:`printed_reduced_inertia_error`). Pinocchio builds M from the URDF and
agrees with the consistent forms.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.description.parameters import PlatformParameters
from mobman.errors import InputError

# ---------------------------------------------------------------- the map


def _pc_offset(robot: MobileManipulator) -> FloatArray:
    return np.asarray(robot.platform_com_m, dtype=float)


def to_paper(robot: MobileManipulator, coords: FloatArray) -> FloatArray:
    """(xc, yc, phi, theta_r, theta_l) from mobman's minimal coordinates (rows of a 2-D ``coords``
    one by one)."""
    x, y, phi = coords[..., 0], coords[..., 1], coords[..., 2]
    px, py = _pc_offset(robot)
    c, s = np.cos(phi), np.sin(phi)
    wr, wl = coords[..., robot.wheel_v_indices[0]], coords[..., robot.wheel_v_indices[1]]
    return np.stack([x + c * px - s * py, y + s * px + c * py, phi, wr, wl], axis=-1)


def from_paper(robot: MobileManipulator, q_paper: ArrayLike, arm: ArrayLike | None = None) -> FloatArray:
    """Minimal coordinates for (xc, yc, phi, theta_r, theta_l) and the arm joint values ``arm``."""
    qp = np.asarray(q_paper, dtype=float)
    if qp.shape != (5,):
        raise InputError(f"q_paper must have shape (5,), got {qp.shape}")
    px, py = _pc_offset(robot)
    c, s = np.cos(qp[2]), np.sin(qp[2])
    z = robot.neutral_coordinates(x=qp[0] - c * px + s * py, y=qp[1] - s * px - c * py, heading=qp[2], arm=arm)
    z[robot.wheel_v_indices] = qp[3:5]
    return z


def velocity_map(robot: MobileManipulator, q_paper: FloatArray) -> FloatArray:
    """T(q), (nv, 5): Pinocchio's velocity v = T qdot_paper (arm joints at rest)."""
    px, py = _pc_offset(robot)
    c, s = np.cos(q_paper[2]), np.sin(q_paper[2])
    t = np.zeros((robot.nv, 5))
    # platform-frame origin velocity, in the platform frame: R^T Pc_dot - phidot J p_c
    t[0, 0], t[0, 1], t[0, 2] = c, s, py
    t[1, 0], t[1, 1], t[1, 2] = -s, c, -px
    t[2, 2] = 1.0
    t[robot.wheel_v_indices[0], 3] = 1.0
    t[robot.wheel_v_indices[1], 4] = 1.0
    return t


def _velocity_map_rate(robot: MobileManipulator, q_paper: FloatArray, qdot_paper: FloatArray) -> FloatArray:
    """dT/dt qdot_paper."""
    c, s = np.cos(q_paper[2]), np.sin(q_paper[2])
    phid = qdot_paper[2]
    out = np.zeros(robot.nv)
    out[0] = phid * (-s * qdot_paper[0] + c * qdot_paper[1])
    out[1] = phid * (-c * qdot_paper[0] - s * qdot_paper[1])
    return out


def mass_matrix(dynamics: ReducedDynamics, q_paper: FloatArray, arm: FloatArray | None = None) -> FloatArray:
    """Pinocchio's M(q) read in the seed's coordinates, T^T M T, (5, 5)."""
    robot = dynamics.robot
    q = robot.configuration(from_paper(robot, q_paper, arm if robot.n_arm else None))
    t = velocity_map(robot, q_paper)
    return t.T @ dynamics.mass_matrix(q) @ t


def velocity_terms(dynamics: ReducedDynamics, q_paper: FloatArray, qdot_paper: FloatArray) -> FloatArray:
    """Pinocchio's velocity-dependent terms in the seed's coordinates, V(q, qdot), (5,).

    From Lagrange's equations in the new coordinates: V = T^T (M Tdot qdot + h(q, T qdot)).
    """
    robot = dynamics.robot
    q = robot.configuration(from_paper(robot, q_paper))
    t = velocity_map(robot, q_paper)
    v = t @ qdot_paper
    return t.T @ (
        dynamics.mass_matrix(q) @ _velocity_map_rate(robot, q_paper, qdot_paper) + dynamics.nonlinear_effects(q, v)
    )


# ------------------------------------------------------ closed forms (seed)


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
    """The physically consistent M(q) with (xc, yc) = Pc (DESIGN.md section 2), (5, 5)."""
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
