"""mobman: modelling and control of differential-drive mobile manipulators on Pinocchio.

Data flows one way, and the subpackages follow it: :mod:`mobman.description` (parameters, URDF,
named robots) -> :mod:`mobman.core` (model, constraints, dynamics, outputs) -> :mod:`mobman.control`
(the laws) -> :mod:`mobman.sim` (plants, loops, logs, results) -> :mod:`mobman.studies` (the paper's
scenarios, interaction, robustness, sweeps) -> :mod:`mobman.viz` (figures, animations) and the CLI.
:mod:`mobman.backends` holds faster evaluations of the same maths. ``docs/architecture.md`` maps
each equation of the paper to its function.
"""

from mobman.control import (
    ControlOutput,
    CoordinationGains,
    DecouplingSolver,
    Gains,
    LimitedWholeBodyController,
    LimitOptions,
    LinearizingController,
    VelocityCoordinationLaw,
    VelocityGains,
    WholeBodyController,
)
from mobman.core.constraints import RollingConstraints
from mobman.core.dynamics import ReducedDynamics, ReducedTerms
from mobman.core.model import DriveGeometry, MobileManipulator
from mobman.core.orientation import OrientationSample, OrientationTask
from mobman.core.outputs import OutputMap, OutputState, PointOutput, end_effector, reference_point
from mobman.core.planar_arm import PlanarTwoLinkArm
from mobman.core.preferred import PreferredConfiguration, preferred_configuration
from mobman.description.limits import JointLimits, PlatformLimits, RobotLimits, urdf_limits
from mobman.description.loader import load_urdf, mount_arm_urdf
from mobman.description.parameters import PaperRobotParameters, PlanarArmParameters, PlatformParameters
from mobman.description.robots import panda_on_platform, paper_robot, robot_by_name, tiago, ur5_on_platform
from mobman.description.urdf_generator import paper_robot_urdf
from mobman.errors import (
    BuildError,
    ConstraintError,
    DependencyError,
    FrameNameWarning,
    InfeasibleTaskWarning,
    InputError,
    LockedJointWarning,
    MissingLimitWarning,
    MobmanError,
    ModelError,
    NearSingularWarning,
    PathBlockedWarning,
    ReachError,
    RecordError,
    RunInterrupted,
    SimulationError,
    SingularityError,
)
from mobman.paths import (
    CallbackPath,
    CirclePath,
    FigureEightPath,
    LinePath,
    OnlinePath,
    PathSample,
    PathSource,
    SplinePath,
)
from mobman.pose_paths import AxisTowardsPoint, FixedOrientation, LevelAxis, PosePath, SlerpOrientation
from mobman.sim.actuation import ActuationOptions
from mobman.sim.faults import Faults
from mobman.sim.metrics import RunSummary, summarize
from mobman.sim.record import RunInfo, RunLabel
from mobman.sim.results import SimulationResult
from mobman.sim.sensing import SensingOptions
from mobman.sim.simulation import (
    LawSpec,
    PlantSpec,
    RunSpec,
    Simulation,
    SimulationOptions,
    build,
    build_full_mode,
    build_paper_mode,
    simulate,
    simulate_full_mode,
    simulate_paper_mode,
)
from mobman.studies.scenarios import CASE_I, CASE_II, PAPER_CASES, PaperCase, named_spec, run_named, run_paper_case

__version__ = "0.1.0"

__all__ = [
    "ActuationOptions",
    "AxisTowardsPoint",
    "BuildError",
    "CASE_I",
    "CASE_II",
    "CallbackPath",
    "CirclePath",
    "ConstraintError",
    "ControlOutput",
    "CoordinationGains",
    "DecouplingSolver",
    "DependencyError",
    "DriveGeometry",
    "Faults",
    "FigureEightPath",
    "FixedOrientation",
    "FrameNameWarning",
    "Gains",
    "InfeasibleTaskWarning",
    "InputError",
    "JointLimits",
    "LawSpec",
    "LevelAxis",
    "LimitOptions",
    "LimitedWholeBodyController",
    "LinePath",
    "LinearizingController",
    "LockedJointWarning",
    "MissingLimitWarning",
    "MobileManipulator",
    "MobmanError",
    "ModelError",
    "NearSingularWarning",
    "OnlinePath",
    "OrientationSample",
    "OrientationTask",
    "OutputMap",
    "OutputState",
    "PAPER_CASES",
    "PaperCase",
    "PaperRobotParameters",
    "PathBlockedWarning",
    "PathSample",
    "PathSource",
    "PlanarArmParameters",
    "PlanarTwoLinkArm",
    "PlantSpec",
    "PlatformLimits",
    "PlatformParameters",
    "PointOutput",
    "PosePath",
    "PreferredConfiguration",
    "ReachError",
    "RecordError",
    "ReducedDynamics",
    "ReducedTerms",
    "RobotLimits",
    "RollingConstraints",
    "RunInfo",
    "RunInterrupted",
    "RunLabel",
    "RunSpec",
    "RunSummary",
    "SensingOptions",
    "Simulation",
    "SimulationError",
    "SimulationOptions",
    "SimulationResult",
    "SingularityError",
    "SlerpOrientation",
    "SplinePath",
    "VelocityCoordinationLaw",
    "VelocityGains",
    "WholeBodyController",
    "build",
    "build_full_mode",
    "build_paper_mode",
    "end_effector",
    "load_urdf",
    "mount_arm_urdf",
    "named_spec",
    "panda_on_platform",
    "paper_robot",
    "paper_robot_urdf",
    "preferred_configuration",
    "reference_point",
    "robot_by_name",
    "run_named",
    "run_paper_case",
    "simulate",
    "simulate_full_mode",
    "simulate_paper_mode",
    "summarize",
    "tiago",
    "ur5_on_platform",
    "urdf_limits",
]
