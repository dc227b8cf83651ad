"""The seed's coordinates q = (xc, yc, phi, theta_r, theta_l), and Pinocchio's model read in them.

mobman works in Pinocchio's coordinates; this module reads them in the seed's
notation, so that they can be compared with the seed's own closed-form model
(:mod:`mobman.description.paper_model`).

Coordinates: (xc, yc) is the platform mass centre Pc in the world [m], phi the
heading [rad], theta_r, theta_l the wheel angles [rad].

The seed's formulas hold as printed in URDF's z-up frames, with the right
wheel at y = -b: phi increases when theta_r runs faster than theta_l.

Erratum (seed eq. 13). With (xc, yc) = Pc and real wheel bodies the mass
matrix is (docs/model.md)

    M13 = +2 m_w d sin phi,  M23 = -2 m_w d cos phi,
    I = I_c + 2 m_w (d^2 + b^2) + 2 I_m          (I_c about Pc),
    V = (2 m_w d phidot^2 cos phi, 2 m_w d phidot^2 sin phi, 0, 0, 0).

The printed eq. (13) uses M13 = -m_c d sin phi, M23 = m_c d cos phi and
V = -m_c d phidot^2 (cos phi, sin phi, 0, 0, 0), which belong to the
convention with the origin at P0, whose yaw inertia is
I_c + m_c d^2 + 2 m_w b^2 + 2 I_m. Mixing the two overstates the reduced
inertia by (m d^2 r^2 / (2 b^2)) [[1, -1], [-1, 1]], m = m_c + 2 m_w
(:func:`mobman.description.paper_model.printed_reduced_inertia_error`). Pinocchio builds M from the URDF and
agrees with the consistent forms.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from mobman import se2
from mobman._types import FloatArray
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.errors import InputError

# ---------------------------------------------------------------- the map


def _pc_offset(robot: MobileManipulator) -> FloatArray:
    return np.asarray(robot.platform_com_m, dtype=float)


def to_paper(robot: MobileManipulator, coords: FloatArray) -> FloatArray:
    """(xc, yc, phi, theta_r, theta_l) from mobman's minimal coordinates.

    The rows of a 2-D ``coords`` are converted one by one.
    """
    x, y, phi = coords[..., 0], coords[..., 1], coords[..., 2]
    pc = se2.platform_to_world(x, y, phi, _pc_offset(robot))
    wr, wl = coords[..., robot.wheel_v_indices[0]], coords[..., robot.wheel_v_indices[1]]
    return np.stack([pc[..., 0], pc[..., 1], phi, wr, wl], axis=-1)


def from_paper(robot: MobileManipulator, q_paper: ArrayLike, arm: ArrayLike | None = None) -> FloatArray:
    """Minimal coordinates for (xc, yc, phi, theta_r, theta_l) and the arm joint values ``arm``."""
    qp = np.asarray(q_paper, dtype=float)
    if qp.shape != (5,):
        raise InputError(f"q_paper must have shape (5,), got {qp.shape}")
    p0 = qp[:2] - se2.rotate(qp[2], _pc_offset(robot))  # the platform frame's origin: Pc less R(phi) Pc's offset
    z = robot.neutral_coordinates(x=float(p0[0]), y=float(p0[1]), heading=qp[2], arm=arm)
    z[robot.wheel_v_indices] = qp[3:5]
    return z


def velocity_map(robot: MobileManipulator, q_paper: FloatArray) -> FloatArray:
    """T(q), (nv, 5): Pinocchio's velocity v = T qdot_paper (arm joints at rest)."""
    px, py = _pc_offset(robot)
    t = np.zeros((robot.nv, 5))
    # platform-frame origin velocity, in the platform frame: R^T Pc_dot - phidot J p_c
    t[:2, :2] = se2.rotation_matrix(float(q_paper[2])).T
    t[0, 2], t[1, 2] = py, -px
    t[2, 2] = 1.0
    t[robot.wheel_v_indices[0], 3] = 1.0
    t[robot.wheel_v_indices[1], 4] = 1.0
    return t


def _velocity_map_rate(robot: MobileManipulator, q_paper: FloatArray, qdot_paper: FloatArray) -> FloatArray:
    """dT/dt qdot_paper: d(R^T)/dt Pc_dot = phidot R^T (-J) Pc_dot, with -J (x, y) = (y, -x)."""
    out = np.zeros(robot.nv)
    out[:2] = qdot_paper[2] * se2.unrotate(q_paper[2], (qdot_paper[1], -qdot_paper[0]))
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
