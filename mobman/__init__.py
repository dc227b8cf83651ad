"""mobman: modelling and control of differential-drive mobile manipulators on Pinocchio.

Data flows one way: description (URDF, parameters) -> model -> constraints ->
dynamics -> outputs -> control -> paths -> simulation -> scenarios, figures,
animation, CLI.
"""

from mobman.backends.native import NativeModel
from mobman.backends.paper_mode import PaperModeModel, PlatformState
from mobman.control import ControlOutput, DecouplingSolver, Gains, LinearizingController
from mobman.control.whole_body import CoordinationGains, WholeBodyController
from mobman.core.constraints import RollingConstraints
from mobman.core.dynamics import ReducedDynamics, ReducedTerms
from mobman.core.model import DriveGeometry, MobileManipulator
from mobman.core.outputs import OutputMap, OutputState, PointOutput, end_effector, reference_point
from mobman.core.planar_arm import PlanarTwoLinkArm
from mobman.core.preferred import PreferredConfiguration, preferred_configuration
from mobman.description.loader import load_urdf, mount_arm_urdf
from mobman.description.parameters import PaperRobotParameters, PlanarArmParameters, PlatformParameters
from mobman.description.robots import panda_on_platform, paper_robot, robot_by_name, tiago, ur5_on_platform
from mobman.description.urdf_generator import paper_robot_urdf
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
from mobman.sim.faults import Faults
from mobman.sim.metrics import RunSummary, summarize
from mobman.sim.results import SimulationResult
from mobman.sim.simulation import SimulationOptions, simulate_full_mode, simulate_paper_mode
from mobman.studies.scenarios import CASE_I, CASE_II, PAPER_CASES, PaperCase, run_named, run_paper_case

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
