""":class:`MujocoPlant`: a :class:`mobman.sim.plants.Plant` on MuJoCo's model of the robot.

The model is :func:`mobman.sim.mujoco.mjcf.mjcf_model`'s: the platform is a free body on soft wheel
and caster contacts, so unlike mobman's exact plants its wheels may slip and it may sink, pitch and
roll a little (by about 0.1 mm and 1e-5 rad under its own weight with MuJoCo's default contacts).
The plant speaks mobman's coordinates (:mod:`mobman.sim.plants`): ``coords`` are x, y and the
heading of the platform frame P in the world W (the heading from the free joint's quaternion,
unwrapped so that it is continuous in time), then every joint's value in Pinocchio's velocity
order; ``nu`` are the wheel and arm joint rates. MuJoCo's free-joint velocity is its linear
velocity in W and its angular velocity in P; :meth:`MujocoPlant.base_twist` expresses both in P.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mobman import se2
from mobman._types import FloatArray
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.errors import InputError
from mobman.sim.mujoco.mjcf import MujocoModel, mjcf_model
from mobman.sim.mujoco.options import MujocoOptions, mujoco_module
from mobman.sim.options import DIVERGENCE_BOUND

#: How long :meth:`MujocoPlant.reset` lets the robot settle on its contacts [s]: ten time constants
#: of MuJoCo's default contact (0.02 s, critically damped).
SETTLE_S = 0.2
#: ``step`` accepts dt [s] when ``|timestep * substeps - dt| <= DT_RTOL * dt``.
DT_RTOL = 1e-12
_BOUND_SQUARED = DIVERGENCE_BOUND**2


class MujocoPlant:
    """The MuJoCo plant of ``robot``.

    Args:
        robot: the simulated robot (with a payload, if any, already in its Pinocchio model).
        options: how the MuJoCo model is built; a loop with control period dt and n substeps passes
            ``timestep_s = dt / n``.
        dynamics: mobman's model of ``robot`` (``ReducedDynamics(robot, "full")``, built when None).

    Attributes:
        backend: ``"mujoco"``.
        dynamics: mobman's full-mode dynamics of ``robot``.
        mujoco_model: the compiled model and its address maps.
        data: MuJoCo's ``MjData`` (the true state).

    Raises:
        DependencyError: MuJoCo is not installed.
        ModelError: the robot cannot be modelled (see :func:`mobman.sim.mujoco.mjcf.mjcf_model`).
        InputError: ``dynamics`` is not the full-mode dynamics of ``robot``.
    """

    backend = "mujoco"

    def __init__(
        self, robot: MobileManipulator, options: MujocoOptions | None = None, *, dynamics: ReducedDynamics | None = None
    ):
        if dynamics is not None and (dynamics.robot is not robot or dynamics.mode != "full"):
            raise InputError("dynamics must be ReducedDynamics(robot, 'full') of the plant's robot")
        self._mj = mujoco_module()
        self.dynamics = dynamics if dynamics is not None else ReducedDynamics(robot, "full")
        self.configuration = robot.configuration_unchecked
        self.mujoco_model: MujocoModel = mjcf_model(robot, options)
        self.model: Any = self.mujoco_model.model
        self.data: Any = self._mj.MjData(self.model)
        mm = self.mujoco_model
        self._qpos, self._qvel, self._ctrl = self.data.qpos, self.data.qvel, self.data.ctrl
        self._bad_ctrl = self.data.warning[self._mj.mjtWarning.mjWARN_BADCTRL]
        # coords = qpos[_coords_from] with entry 2 (the heading) then overwritten
        self._coords_from = np.concatenate([[0, 1, 0], mm.joint_qpos]).astype(np.intp)
        self._joint_qpos, self._nu_dof = mm.joint_qpos, mm.nu_dof
        self._base_from_wheels = self.dynamics.constraints.base_from_wheels
        self._n_nu = robot.n_nu
        self._heading = 0.0
        self._accepted: tuple[float, int] | None = None
        self.reset(robot.neutral_coordinates(), np.zeros(robot.n_nu))

    # ------------------------------------------------------------------ set the state
    def reset(self, coords: FloatArray, nu: FloatArray) -> None:
        """Put the platform at (x, y, heading) = ``coords[:3]``, the joints at ``coords[3:]``, moving with ``nu``.

        The platform stands on the floor and rolls: its twist is ``base_from_wheels @ nu[:2]``.

        First the robot, its joints locked at ``coords[3:]`` (the model's inactive joint locks, joint
        limits off), settles on its contacts at rest for :data:`SETTLE_S`; then x, y, heading and the
        joints are set to the exact values asked, keeping the settled height, roll and pitch (about
        -0.1 mm and 1e-5 rad), the locks are released and the velocities set.

        Raises:
            InputError: coords or nu of the wrong shape or not finite.
        """
        self.failure: str | None = None  # why the last step failed, when MuJoCo refused its torques
        robot = self.dynamics.robot
        z = np.asarray(coords, dtype=float)
        v = np.asarray(nu, dtype=float)
        if z.shape != (robot.nv,) or v.shape != (self._n_nu,):
            raise InputError(f"reset needs coords of shape ({robot.nv},) and nu of shape ({self._n_nu},)")
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(v))):
            raise InputError("reset needs finite coords and nu")
        height, quat = self._settle(z)
        mj, m, d = self._mj, self.model, self.data
        mj.mj_resetData(m, d)
        self._place(z, height, quat)
        twist = self._base_from_wheels @ v[:2]
        vx, vy = se2.rotate_xy(math.cos(z[2]), math.sin(z[2]), twist[0], twist[1])  # the twist in W
        self._qvel[0:3] = (vx, vy, 0.0)
        self._qvel[3:6] = (0.0, 0.0, twist[2])
        self._qvel[self._nu_dof] = v
        self._heading = float(z[2])
        mj.mj_forward(m, d)

    def _settle(self, coords: FloatArray) -> tuple[float, FloatArray]:
        """The height [m] of P and its orientation (w, x, y, z) in W after the robot has settled.

        The robot, rigid at ``coords[3:]``, rests on its contacts for :data:`SETTLE_S`, turned to ``coords[2]``.
        """
        mj, m, d = self._mj, self.model, self.data
        holds = self.mujoco_model.joint_holds
        mj.mj_resetData(m, d)
        self._place(coords, 0.0, se2.yaw_quaternion(coords[2]))
        flags = int(m.opt.disableflags)
        m.eq_data[holds, 0] = coords[3:] - m.qpos0[self._joint_qpos]
        d.eq_active[holds] = True
        m.opt.disableflags = flags | int(mj.mjtDisableBit.mjDSBL_LIMIT)
        try:
            mj.mj_step(m, d, max(1, int(round(SETTLE_S / m.opt.timestep))))
        finally:
            m.opt.disableflags = flags
            d.eq_active[holds] = False
        settled = self._qpos[3:7].copy()
        quat = np.empty(4)
        # a turn about W's z axis sets the heading and keeps the settled roll and pitch
        mj.mju_mulQuat(quat, se2.yaw_quaternion(coords[2] - se2.quaternion_yaw(settled)), settled)
        return float(self._qpos[2]), quat

    def _place(self, coords: FloatArray, height: float, quat: FloatArray) -> None:
        """Platform at (x, y, ``height``) with orientation ``quat``, joints at ``coords[3:]``, at rest."""
        self._qpos[0:3] = (coords[0], coords[1], height)
        self._qpos[3:7] = quat
        self._qpos[self._joint_qpos] = coords[3:]
        self._qvel[:] = 0.0
        self._mj.mj_forward(self.model, self.data)

    # ------------------------------------------------------------------ read the state
    def state(self) -> tuple[FloatArray, FloatArray]:
        """(coords, nu) now, fresh arrays.

        coords: x, y [m], heading [rad] of P in W, the joint values [rad, m] in Pinocchio's velocity order; nu: the
        wheel and arm joint rates [rad/s, m/s].
        """
        qpos = self._qpos
        coords: FloatArray = qpos[self._coords_from]
        w, x, y, z = qpos[3], qpos[4], qpos[5], qpos[6]
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        self._heading = heading = self._heading + math.remainder(yaw - self._heading, math.tau)
        coords[2] = heading
        nu: FloatArray = self._qvel[self._nu_dof]
        return coords, nu

    def base_twist(self) -> FloatArray:
        """The platform's true (forward [m/s], lateral [m/s], yaw rate [rad/s]), in P.

        These are the velocity of P's origin and its angular velocity about P's z axis.
        """
        qpos, qvel = self._qpos, self._qvel
        w, x, y, z = qpos[3], qpos[4], qpos[5], qpos[6]
        vx, vy, vz = qvel[0], qvel[1], qvel[2]
        # first two rows of R^T (R: P's orientation in W) applied to the world velocity
        forward = (1 - 2 * (y * y + z * z)) * vx + 2 * (x * y + w * z) * vy + 2 * (x * z - w * y) * vz
        lateral = 2 * (x * y - w * z) * vx + (1 - 2 * (x * x + z * z)) * vy + 2 * (y * z + w * x) * vz
        return np.array([forward, lateral, qvel[5]])

    # ------------------------------------------------------------------ advance
    def step(self, tau: FloatArray, dt: float, substeps: int) -> bool:
        """Hold the torques ``tau`` for ``substeps`` MuJoCo steps, which must make ``dt`` [s]; False on failure.

        ``tau`` holds the actuator torques in the order of nu [N m or N], unclipped. The step fails when qpos or
        qvel are not finite or beyond :data:`mobman.sim.options.DIVERGENCE_BOUND`, or when MuJoCo refused a
        torque (NaN, infinite or beyond 1e10: it then applies zero instead); :attr:`failure` then names the joint
        and the torque.

        Raises:
            InputError: ``timestep * substeps`` differs from ``dt`` by more than :data:`DT_RTOL`
                relative, or ``tau`` has the wrong size.
        """
        if self._accepted != (dt, substeps):
            self._check_period(dt, substeps)
        if len(tau) != self._n_nu:
            raise InputError(f"tau must have {self._n_nu} entries (the order of nu), got {len(tau)}")
        refused = self._bad_ctrl.number
        self._ctrl[:] = tau
        self._mj.mj_step(self.model, self.data, substeps)
        if self._bad_ctrl.number != refused:  # MuJoCo zeroed a NaN, infinite or huge (> 1e10) torque
            self.failure = _refusal(tau, self.mujoco_model.actuated_joints)
            return False
        qpos, qvel = self._qpos, self._qvel
        if qpos.dot(qpos) + qvel.dot(qvel) <= _BOUND_SQUARED:  # then every entry is within the bound
            return True
        return bool(np.abs(qpos).max() <= DIVERGENCE_BOUND and np.abs(qvel).max() <= DIVERGENCE_BOUND)  # NaN: False

    def _check_period(self, dt: float, substeps: int) -> None:
        h = float(self.model.opt.timestep)
        if not (isinstance(substeps, (int, np.integer)) and substeps >= 1):
            raise InputError(f"substeps must be an integer >= 1, got {substeps!r}")
        if not abs(h * substeps - dt) <= DT_RTOL * abs(dt):
            raise InputError(
                f"MuJoCo's time step {h!r} s times {substeps} substeps is not the period dt = {dt!r} s; "
                "build the plant with MujocoOptions(timestep_s=dt / substeps)"
            )
        self._accepted = (dt, substeps)


def _refusal(tau: FloatArray, joints: tuple[str, ...]) -> str:
    """Why MuJoCo refused ``tau``: the first joint whose torque is NaN, infinite or beyond its 1e10 bound."""
    values = np.asarray(tau, dtype=float)
    bad = np.flatnonzero(~np.isfinite(values) | (np.abs(values) > _MUJOCO_CTRL_BOUND))
    j = int(bad[0]) if len(bad) else int(np.argmax(np.abs(values)))
    return (
        f"MuJoCo refused the torque {values[j]:.3g} on {joints[j]} (NaN, infinite or beyond "
        f"{_MUJOCO_CTRL_BOUND:g}; it would have applied zero)"
    )


#: MuJoCo's bound on a control before it refuses it (and applies zero, with the warning mjWARN_BADCTRL).
_MUJOCO_CTRL_BOUND = 1e10
