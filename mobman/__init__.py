"""mobman: modelling and control of differential-drive mobile manipulators on Pinocchio.

Data flows one way: description (URDF, parameters) -> model -> constraints ->
dynamics -> outputs -> control -> paths -> simulation -> scenarios, figures,
animation, CLI.
"""

from mobman.constraints import RollingConstraints
from mobman.control import ControlOutput, DecouplingSolver, Gains, LinearizingController
from mobman.coordination import CoordinationGains, WholeBodyController
from mobman.dynamics import ReducedDynamics, ReducedTerms
from mobman.errors import (
    BuildError,
    ConstraintError,
    InputError,
    MobmanError,
    ModelError,
    ReachError,
    SimulationError,
    SingularityError,
)
from mobman.faults import Faults
from mobman.loader import load_urdf, mount_arm_urdf
from mobman.metrics import RunSummary, summarize
from mobman.model import DriveGeometry, MobileManipulator
from mobman.native import NativeModel
from mobman.outputs import OutputMap, OutputState, PointOutput, end_effector, reference_point
from mobman.paper_mode import PaperModeModel, PlatformState
from mobman.parameters import PaperRobotParameters, PlanarArmParameters, PlatformParameters
from mobman.paths import (
    CallbackPath,
    CirclePath,
    FigureEightPath,
    FloatPath,
    LinePath,
    OnlinePath,
    PathSample,
    PathSource,
    SplinePath,
)
from mobman.planar_arm import PlanarTwoLinkArm
from mobman.preferred import PreferredConfiguration, preferred_configuration
from mobman.results import SimulationResult
from mobman.robots import panda_on_platform, paper_robot, robot_by_name, tiago, ur5_on_platform
from mobman.scenarios import CASE_I, CASE_II, PAPER_CASES, PaperCase, run_named, run_paper_case
from mobman.simulation import SimulationOptions, simulate_full_mode, simulate_paper_mode
from mobman.urdf_generator import paper_robot_urdf

__version__ = "0.1.0"

__all__ = [
    "CASE_I",
    "CASE_II",
    "BuildError",
    "CallbackPath",
    "CirclePath",
    "ConstraintError",
    "ControlOutput",
    "CoordinationGains",
    "DriveGeometry",
    "Faults",
    "FigureEightPath",
    "Gains",
    "InputError",
    "LinePath",
    "LinearizingController",
    "DecouplingSolver",
    "PaperModeModel",
    "PlatformState",
    "MobileManipulator",
    "MobmanError",
    "ModelError",
    "NativeModel",
    "OnlinePath",
    "OutputMap",
    "OutputState",
    "PAPER_CASES",
    "PaperCase",
    "PaperRobotParameters",
    "PathSample",
    "FloatPath",
    "PathSource",
    "PlanarArmParameters",
    "PlanarTwoLinkArm",
    "PlatformParameters",
    "PointOutput",
    "PreferredConfiguration",
    "ReachError",
    "ReducedDynamics",
    "ReducedTerms",
    "RollingConstraints",
    "RunSummary",
    "SimulationError",
    "SimulationOptions",
    "SimulationResult",
    "SingularityError",
    "SplinePath",
    "WholeBodyController",
    "end_effector",
    "load_urdf",
    "mount_arm_urdf",
    "panda_on_platform",
    "paper_robot",
    "paper_robot_urdf",
    "preferred_configuration",
    "reference_point",
    "robot_by_name",
    "run_named",
    "run_paper_case",
    "simulate_full_mode",
    "simulate_paper_mode",
    "summarize",
    "tiago",
    "ur5_on_platform",
]
