"""The seed's two simulation cases, fixed as one documented scenario (DESIGN.md section 3).

The paper robot starts at the origin facing +X, at rest, its arm in the
configuration of maximum manipulability (theta_1 = 0, theta_2 = -90 deg), which
puts the end effector, and so Pr, at (0.8, -0.5) m in the Pc frame. The end
effector then moves at 0.5 m/s along a straight line through its start point:

* case i: along +Y, perpendicular to the initial heading;
* case ii: at -45 deg to X.

Gains Kp = Kd = 4, control at 1 kHz, 10 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mobman._validation import finite_float
from mobman.control import Gains
from mobman.model import FloatArray, MobileManipulator
from mobman.parameters import PaperRobotParameters
from mobman.paths import LinePath
from mobman.planar_arm import PlanarTwoLinkArm
from mobman.results import SimulationResult
from mobman.robots import paper_robot
from mobman.simulation import SimulationOptions, simulate_paper_mode


@dataclass(frozen=True)
class PaperCase:
    """One of the seed's cases: a straight end-effector path through the start point.

    Attributes:
        name: file-name friendly label.
        title: one line for figures.
        path_angle_deg: direction of the path from the world X axis [deg].
        speed_m_s: end-effector speed [m/s].
        duration_s: simulated time [s].
    """

    name: str
    title: str
    path_angle_deg: float
    speed_m_s: float = 0.5
    duration_s: float = 10.0

    def __post_init__(self) -> None:
        finite_float("path_angle_deg", self.path_angle_deg)
        finite_float("speed_m_s", self.speed_m_s, positive=True)
        finite_float("duration_s", self.duration_s, positive=True)


CASE_I = PaperCase("case_i", "case i: path along +Y (perpendicular to the initial heading)", 90.0)
CASE_II = PaperCase("case_ii", "case ii: path at -45 deg to X", -45.0)
PAPER_CASES: tuple[PaperCase, ...] = (CASE_I, CASE_II)


def preferred_reference_point(robot: MobileManipulator, elbow_sign: float = -1.0) -> FloatArray:
    """Pr: where the end effector sits, in the platform frame, when the arm maximizes manipulability [m]."""
    return PlanarTwoLinkArm.from_robot(robot).preferred_point_m(elbow_sign)


def platform_outline(params: PaperRobotParameters) -> FloatArray:
    """The chassis rectangle in the platform frame, (5, 2) closed polygon [m]."""
    p = params.platform
    hl, hw = p.chassis_length / 2.0, p.chassis_width / 2.0
    x = np.array([-hl, hl, hl, -hl, -hl]) + p.d
    y = np.array([-hw, -hw, hw, hw, -hw])
    return np.column_stack([x, y])


def run_paper_case(
    case: PaperCase,
    *,
    params: PaperRobotParameters | None = None,
    gains: Gains | None = None,
    control_rate_hz: float = 1000.0,
    progress: bool = False,
) -> SimulationResult:
    """Simulate one of the seed's cases in paper mode and return its log."""
    params = params or PaperRobotParameters()
    robot = paper_robot(None if params == PaperRobotParameters() else params)
    arm = PlanarTwoLinkArm.from_robot(robot)
    pr = arm.preferred_point_m(-1.0)
    start = pr  # the platform starts at the origin heading +X: platform frame = world frame
    path = LinePath((float(start[0]), float(start[1])), math.radians(case.path_angle_deg), case.speed_m_s)
    return simulate_paper_mode(
        robot,
        path,
        pr,
        gains=gains or Gains(4.0, 4.0),
        initial_coords=robot.neutral_coordinates(arm=arm.preferred_configuration(-1.0)),
        options=SimulationOptions(duration_s=case.duration_s, control_rate_hz=control_rate_hz, progress=progress),
        metadata={
            "case": case.name,
            "title": case.title,
            "path_angle_deg": case.path_angle_deg,
            "path_speed_m_s": case.speed_m_s,
            "platform_outline_m": platform_outline(params).tolist(),
        },
    )
