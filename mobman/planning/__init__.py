"""The platform's receding-horizon planner above the law (needs ``mobman[planner]``: CasADi with IPOPT).

The law sees one control period; around obstacles, and with a base that backs up only slowly, what the platform needs
is known seconds ahead. :mod:`mobman.planning.ocp` plans P0's motion over a horizon (its diff-drive kinematics,
heading included; the base profile's limits, the reverse one included; the obstacles' clearances from the
footprint; the hand within the arm's workspace, :mod:`mobman.planning.reach`), :mod:`mobman.planning.planner` makes
a plan at its own rate in its own thread, and the law tracks Pr's planned motion
(:mod:`mobman.control.plan_tracking`) with its rows kept as the safety layer.
"""

from __future__ import annotations

from mobman.planning.bounds import MotionLimits, motion_limits
from mobman.planning.ocp import PlannerOptions, PlanResult, PlatformOcp, PlatformPlan
from mobman.planning.planner import PlannerRecord, PlatformPlanner, platform_planner
from mobman.planning.reach import ArmWorkspace, arm_workspace

__all__ = [
    "ArmWorkspace",
    "MotionLimits",
    "PlanResult",
    "PlannerOptions",
    "PlannerRecord",
    "PlatformOcp",
    "PlatformPlan",
    "PlatformPlanner",
    "arm_workspace",
    "motion_limits",
    "platform_planner",
]
