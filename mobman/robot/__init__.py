"""The public robot interface: any plant, simulated or real, behind one protocol of named joints.

* :mod:`mobman.robot.interface`: :class:`Robot` (read a state, write a command, let a period pass), the state and the
  commands by joint name.
* :mod:`mobman.robot.joints`: :class:`JointLayout`, joint names to mobman's coordinates and back.
"""

from mobman.robot.interface import (
    INTERFACES,
    EffortCommand,
    Interface,
    RateCommand,
    Robot,
    RobotState,
    check_robot,
    zero_rates,
)
from mobman.robot.joints import JointLayout

__all__ = [
    "INTERFACES",
    "EffortCommand",
    "Interface",
    "JointLayout",
    "RateCommand",
    "Robot",
    "RobotState",
    "check_robot",
    "zero_rates",
]
