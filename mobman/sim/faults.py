"""Faults and model mismatch: how the real robot departs from the controller's model.

A :class:`Faults` value describes, for one run of the full-mode simulator,

* sensor noise: zero-mean Gaussian noise on the measured minimal coordinates
  (std ``coordinate_noise`` [m, rad]) and on the measured independent velocities
  (std ``rate_noise`` [rad/s]), from a seeded generator (runs are reproducible);
* torque saturation: every commanded torque is clipped at the joint's URDF
  ``effort`` limit before it reaches the plant;
* an unknown payload: a point mass ``payload_kg`` [kg] at the end-effector frame
  of the *plant*, which the controller's model does not have;
* a wrong wheel radius: the controller's model uses r (1 + ``wheel_radius_error``);
* a lost command path (velocity interface): from ``command_loss_start_s`` [s] for ``command_loss_s`` [s] no command
  of the law reaches the drives (a stalled law, a dropped connection). The arm's drives hold the last rate they
  got, as a forward velocity controller does; the base controller stops the base once its last command is older
  than its ``cmd_vel_timeout`` (:class:`mobman.sim.base_controller.BaseLimiter`).

The plant is always simulated with the true model; only the controller is fooled.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.core.model import MobileManipulator
from mobman.description.limits import urdf_limits
from mobman.errors import InputError


@dataclass(frozen=True)
class Faults:
    """See the module docstring. The default is the nominal case: no fault at all."""

    coordinate_noise: float = 0.0
    rate_noise: float = 0.0
    seed: int = 0
    torque_saturation: bool = False
    payload_kg: float = 0.0
    wheel_radius_error: float = 0.0
    command_loss_start_s: float | None = None
    command_loss_s: float = 0.0

    def __post_init__(self) -> None:
        if self.command_loss_start_s is not None:
            finite_float("command_loss_start_s", self.command_loss_start_s, nonnegative=True)
        finite_float("command_loss_s", self.command_loss_s, nonnegative=True)
        if self.command_loss_s > 0.0 and self.command_loss_start_s is None:
            raise InputError("command_loss_s needs command_loss_start_s, when the commands stop arriving")
        finite_float("coordinate_noise", self.coordinate_noise, nonnegative=True)
        finite_float("rate_noise", self.rate_noise, nonnegative=True)
        finite_float("payload_kg", self.payload_kg, nonnegative=True)
        err = finite_float("wheel_radius_error", self.wheel_radius_error)
        if not -0.5 < err < 0.5:
            raise InputError(f"wheel_radius_error is a relative error and must lie in (-0.5, 0.5), got {err}")
        if not isinstance(self.seed, (int, np.integer)):
            raise InputError(f"seed must be an integer, got {self.seed!r}")

    def command_lost(self, t_s: float) -> bool:
        """Whether no command of the law reaches the drives at time ``t_s`` [s] (module docstring)."""
        start = self.command_loss_start_s
        return start is not None and start <= t_s < start + self.command_loss_s

    @property
    def noisy(self) -> bool:
        """True when the measured coordinates or rates get noise (``coordinate_noise`` or ``rate_noise`` > 0)."""
        return self.coordinate_noise > 0.0 or self.rate_noise > 0.0

    def describe(self) -> str:
        """The faults in words, separated by semicolons ("nominal" when there is none)."""
        parts = []
        if self.coordinate_noise or self.rate_noise:
            parts.append(f"sensor noise {self.coordinate_noise:g} m|rad, {self.rate_noise:g} rad/s")
        if self.torque_saturation:
            parts.append("torques saturated at the URDF effort limits")
        if self.payload_kg:
            parts.append(f"unknown {self.payload_kg:g} kg payload at the end effector")
        if self.wheel_radius_error:
            parts.append(f"controller's wheel radius off by {100 * self.wheel_radius_error:+g} %")
        if self.command_loss_s:
            parts.append(f"no command reaches the drives for {self.command_loss_s:g} s from "
                         f"t = {self.command_loss_start_s:g} s")  # fmt: skip
        return "; ".join(parts) or "nominal"


def with_payload(robot: MobileManipulator, mass_kg: float) -> MobileManipulator:
    """A copy of ``robot`` carrying a point mass ``mass_kg`` [kg] at its end-effector frame."""
    if mass_kg == 0.0:
        return robot
    model = pin.Model(robot.model)
    frame = model.frames[robot.end_effector_frame_id]
    point = pin.Inertia(mass_kg, frame.placement.translation.copy(), np.zeros((3, 3)))
    model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + point
    return dataclasses.replace(robot, model=model, name=f"{robot.name} + {mass_kg:g} kg payload")


def with_wheel_radius(robot: MobileManipulator, radius_m: float) -> MobileManipulator:
    """A copy of ``robot`` whose drive geometry claims wheel radius ``radius_m`` [m]."""
    r = finite_float("wheel radius", radius_m, positive=True)
    return dataclasses.replace(robot, drive=dataclasses.replace(robot.drive, wheel_radius_m=r))


def plant_robot(robot: MobileManipulator, faults: Faults) -> MobileManipulator:
    """The robot as it really is (with the payload)."""
    return with_payload(robot, faults.payload_kg)


def controller_robot(robot: MobileManipulator, faults: Faults) -> MobileManipulator:
    """The robot as the controller believes it is (with the wrong wheel radius)."""
    if faults.wheel_radius_error == 0.0:
        return robot
    return with_wheel_radius(robot, robot.drive.wheel_radius_m * (1.0 + faults.wheel_radius_error))


def torque_limits(robot: MobileManipulator) -> FloatArray:
    """URDF effort limits of the actuated joints in the order of nu [N m or N]; inf where none is given.

    They are the efforts of :func:`mobman.description.limits.urdf_limits`.
    """
    return urdf_limits(robot).joints.arrays()[0]
