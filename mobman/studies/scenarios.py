"""The seed's two simulation cases, fixed as one documented scenario (docs/model.md).

The paper robot starts at the origin facing +X, at rest, its arm in the
configuration of maximum manipulability (theta_1 = 0, theta_2 = -90 deg), which
puts the end effector, and so Pr, at (0.8, -0.5) m in the Pc frame. The end
effector then moves at 0.5 m/s along a straight line through its start point:

* case i: along +Y, perpendicular to the initial heading;
* case ii: at -45 deg to X.

Gains Kp = Kd = 4, control at 1 kHz, 10 s.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.backends.native.model import Backend
from mobman.control.clearance import ClearanceOptions
from mobman.control.gains import Gains
from mobman.control.whole_body import Compensation, Coordination
from mobman.core.model import MobileManipulator
from mobman.core.planar_arm import PlanarTwoLinkArm
from mobman.core.preferred import (
    MIN_WRIST_REGULARITY,
    PreferredConfiguration,
    preferred_configuration,
    wrist_regularity,
)
from mobman.description.limits import RobotLimits, urdf_limits
from mobman.description.obstacles import World
from mobman.description.parameters import PaperRobotParameters
from mobman.description.robots import paper_robot, robot_by_name
from mobman.errors import InputError
from mobman.paths import (
    CallbackPath,
    CirclePath,
    FigureEightPath,
    LinePath,
    OnlinePath,
    PathSource,
    SplinePath,
    StepPath,
    WigglePath,
)
from mobman.planning.ocp import PlannerOptions
from mobman.sim.actuation import ActuationOptions
from mobman.sim.choices import MODES, LimitHandling, Mode, PlantKind
from mobman.sim.options import TRACKING_TOLERANCE_M
from mobman.sim.record import RunLabel
from mobman.sim.results import SimulationResult
from mobman.sim.sensing import SensingOptions
from mobman.sim.simulation import (
    LawSpec,
    PlantSpec,
    RunSpec,
    Simulation,
    SimulationOptions,
    build,
    build_and_run,
    simulate_full_mode,
    simulate_paper_mode,
)
from mobman.studies.hand_orientation import hand_rotation, orientation_task, oriented_path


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


@dataclass(frozen=True)
class _PaperCaseSetup:
    """What both modes of a seed's case start from: the robot, Pr, the path, the start and the run's label."""

    robot: MobileManipulator
    reference_point_m: FloatArray
    arm_q: FloatArray
    path: LinePath
    label: RunLabel


def _paper_case_setup(case: PaperCase, params: PaperRobotParameters | None) -> _PaperCaseSetup:
    params = params or PaperRobotParameters()
    robot = paper_robot(None if params == PaperRobotParameters() else params)
    arm = PlanarTwoLinkArm.from_robot(robot)
    pr = arm.preferred_point_m(-1.0)
    start = pr  # the platform starts at the origin heading +X: platform frame = world frame
    path = LinePath((float(start[0]), float(start[1])), math.radians(case.path_angle_deg), case.speed_m_s)
    label = RunLabel(
        case=case.name,
        title=case.title,
        path_angle_deg=case.path_angle_deg,
        path_speed_m_s=case.speed_m_s,
        platform_outline_m=platform_outline(params).tolist(),
    )
    return _PaperCaseSetup(robot, pr, arm.preferred_configuration(-1.0), path, label)


def run_paper_case(
    case: PaperCase,
    *,
    params: PaperRobotParameters | None = None,
    gains: Gains | None = None,
    control_rate_hz: float = 1000.0,
    progress: bool = False,
) -> SimulationResult:
    """Simulate one of the seed's cases in paper mode and return its log."""
    setup = _paper_case_setup(case, params)
    return simulate_paper_mode(
        setup.robot,
        setup.path,
        setup.reference_point_m,
        gains=gains or Gains(4.0, 4.0),
        initial_coords=setup.robot.neutral_coordinates(arm=setup.arm_q),
        options=SimulationOptions(duration_s=case.duration_s, control_rate_hz=control_rate_hz, progress=progress),
        label=setup.label,
    )


def run_paper_case_full(
    case: PaperCase,
    *,
    plant: PlantKind = "exact",
    actuation: ActuationOptions | None = None,
    sensing: SensingOptions | None = None,
    duration_s: float | None = None,
    control_rate_hz: float = 1000.0,
    progress: bool = False,
) -> SimulationResult:
    """One of the seed's cases in full mode with the seed's coordination, on mobman's plant or on MuJoCo's.

    The seed's coordination: Pr's law takes the end effector's acceleration as feedforward, as the seed's platform law
    does. Through torques or the velocity interface (:func:`mobman.sim.full_loop.build_full_mode`): the seed's case on
    a plant that models the arm's dynamics and, on MuJoCo, the wheels' contacts.
    """
    setup = _paper_case_setup(case, None)
    opts = SimulationOptions(
        duration_s=case.duration_s if duration_s is None else duration_s,
        control_rate_hz=control_rate_hz,
        progress=progress,
    )
    return simulate_full_mode(
        setup.robot,
        setup.path,
        setup.reference_point_m,
        preferred_arm_q=setup.arm_q,
        coordination="seed",
        options=opts,
        plant=plant,
        actuation=actuation,
        sensing=sensing,
        label=replace(setup.label, title=f"{case.title.split(':')[0]}: full mode on the {plant} plant"),
    )


PATH_NAMES: tuple[str, ...] = ("line", "circle", "figure8", "spline", "online", "wiggle", "step")
#: The fast component of the "wiggle" path: amplitude [m], frequency [Hz] (across the mean heading).
WIGGLE = (0.1, 1.0)
#: The "step" path: the target, at rest, jumps by this distance [m] ahead (+X) at this time [s].
STEP = (0.2, 1.0)


def named_path(
    name: str,
    start_m: ArrayLike,
    *,
    speed_m_s: float = 0.3,
    seed: int = 0,
    radius_m: float | None = None,
    center_m: Sequence[float] | None = None,
) -> PathSource:
    """One of :data:`PATH_NAMES`, starting at ``start_m`` (x, y[, z]) and leaving it along +Y.

    line: straight along +Y; circle: radius 1 m (``radius_m``), counter-clockwise, or about ``center_m`` (x, y) in the
    world frame through the start (its radius the distance; with ``radius_m`` too, they must agree to 1 mm);
    figure8: one eight in
    :data:`mobman.paths.SHAPE_PERIOD_S` (10 s, a default run) at the speeds of
    :meth:`mobman.paths.FigureEightPath.at_speed` (half-width speed x 10 s / 4 pi; 0.33-0.71 x speed);
    spline: rest-to-rest through four waypoints over 9 s, then at rest; online: a
    smooth random teleoperator path from ``seed``; wiggle: the online path with a fast component
    across it (:data:`WIGGLE`: 0.1 m at 1 Hz along X); step: the target at rest, then 0.2 m ahead
    (+X) from t = 1 s (:data:`STEP`).
    """
    start = np.asarray(start_m, dtype=float)
    if name != "circle" and (radius_m is not None or center_m is not None):
        raise InputError("{radius_m} and {center_m} shape the circle: choose {path}",
                         options={"radius_m": None, "center_m": None, "path": "circle"})  # fmt: skip
    if name == "line":
        direction = math.pi / 2.0
        if start.size == 2:
            return LinePath((float(start[0]), float(start[1])), direction, speed_m_s)
        return CallbackPath(_line_3d(start, direction, speed_m_s), dims=3, known_in_advance=True)
    if name == "circle":
        return _circle(start, speed_m_s, radius_m, center_m)
    if name == "figure8":
        return FigureEightPath.at_speed(tuple(start), speed_m_s)
    if name == "spline":
        offsets = 0.75 * np.array([[0.0, 0.0], [0.4, 1.0], [-0.3, 2.0], [0.2, 3.0]])
        pts = start[:2] + offsets
        if start.size == 3:
            pts = np.column_stack([pts, np.full(len(pts), start[2])])
        return SplinePath([0.0, 3.0, 6.0, 9.0], pts)
    if name == "online":
        return OnlinePath(start, speed_m_s, math.pi / 2.0, seed=seed)
    if name == "wiggle":
        return WigglePath(OnlinePath(start, speed_m_s, math.pi / 2.0, seed=seed), *WIGGLE)
    if name == "step":
        offset = np.zeros(start.size)
        offset[0] = STEP[0]
        return StepPath(CallbackPath(lambda t: (start, 0.0 * start, 0.0 * start), dims=start.size), offset, STEP[1])
    raise InputError(f"unknown path {name!r}; choose one of {PATH_NAMES}")


#: How far [m] a circle's given radius may differ from its given centre's distance to the start.
CIRCLE_FIT_M = 1e-3


def _circle(
    start: FloatArray, speed_m_s: float, radius_m: float | None, center_m: Sequence[float] | None
) -> CirclePath:
    """The named circle: radius 1 m (or ``radius_m``) from the start along +Y, or about ``center_m`` through it."""
    if center_m is None:
        return CirclePath(tuple(start), 1.0 if radius_m is None else radius_m, speed_m_s)
    c = np.asarray(center_m, dtype=float)
    if c.shape != (2,) or not np.all(np.isfinite(c)):
        raise InputError(f"{{center_m}} must be two finite numbers (x, y) [m], got {center_m!r}",
                         options={"center_m": None})  # fmt: skip
    offset = start[:2] - c
    distance = float(np.hypot(*offset))
    if distance < CIRCLE_FIT_M:
        raise InputError("{center_m} is where the end effector starts: the circle through the start needs a centre "
                         "away from it", options={"center_m": None})  # fmt: skip
    if radius_m is not None and abs(radius_m - distance) > CIRCLE_FIT_M:
        raise InputError(
            f"the end effector starts {distance:.3f} m from {{center_m}} ({c[0]:g}, {c[1]:g}), not {radius_m:g} m: "
            "the circle starts where the hand is, so give one of {radius_m} and {center_m}",
            options={"radius_m": None, "center_m": None},
        )
    heading = math.atan2(offset[1], offset[0]) + math.pi / 2.0  # counter-clockwise: the centre on the left
    return CirclePath(tuple(start), distance, speed_m_s, start_heading_rad=heading)


def _line_3d(
    start: FloatArray, angle: float, speed: float
) -> Callable[[float], tuple[FloatArray, FloatArray, FloatArray]]:
    u = np.array([math.cos(angle), math.sin(angle), 0.0])

    def f(t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        return start + speed * t * u, speed * u, np.zeros(3)

    return f


@dataclass(frozen=True)
class WholeBodySetup:
    """Everything a whole-body run needs: the robot, its preferred configuration (Pr), the output dimension, a label.

    ``label``: its name in mobman.description.robots (or the loaded robot's name).
    """

    robot: MobileManipulator
    preferred: PreferredConfiguration
    ee_dims: int
    label: str = ""

    def start_point(self) -> FloatArray:
        """The end effector's world position at the start (platform at the origin, arm preferred) [m]."""
        return self.preferred.end_effector_m[: self.ee_dims].copy()


def whole_body_setup(robot: str | MobileManipulator) -> WholeBodySetup:
    """Robot, preferred configuration (Pr) and output dimension for a robot by name or a loaded one.

    By name: see mobman.description.robots; loaded: :func:`mobman.description.loader.load_urdf`.
    """
    model = robot_by_name(robot) if isinstance(robot, str) else robot
    pref = preferred_configuration(model)
    label = robot if isinstance(robot, str) else model.name
    return WholeBodySetup(robot=model, preferred=pref, ee_dims=2 if model.arm_is_planar() else 3, label=label)


def named_spec(
    robot: str | MobileManipulator | WholeBodySetup,
    path_name: str,
    mode: Mode = "full",
    *,
    duration_s: float = 10.0,
    control_rate_hz: float = 1000.0,
    compensation: Compensation = "full",
    coordination: Coordination = "arm_leads",
    speed_m_s: float = 0.3,
    seed: int = 0,
    progress: bool = False,
    log_every: int = 1,
    backend: Backend = "auto",
    limits: RobotLimits | Literal["urdf"] | None = None,
    limit_handling: LimitHandling = "qp",
    plant: PlantKind = "exact",
    actuation: ActuationOptions | None = None,
    sensing: SensingOptions | None = None,
    world: World | None = None,
    avoidance: bool = True,
    clearance: ClearanceOptions | None = None,
    tracking_tolerance_m: float = TRACKING_TOLERANCE_M,
    radius_m: float | None = None,
    center_m: Sequence[float] | None = None,
    path: PathSource | None = None,
    orientation: str = "free",
    tool_axis: Sequence[float] | None = None,
    planner: PlannerOptions | None = None,
) -> RunSpec:
    """The :class:`mobman.sim.spec.RunSpec` of one coordinated run of a robot on a named path, in paper or full mode.

    :func:`build_named` builds it, :func:`run_named` runs it; :func:`mobman.sim.simulation.build` and
    :func:`mobman.sim.simulation.simulate` take it, and :meth:`RunSpec.replace` changes it.

    ``robot``: a name of mobman.description.robots, a loaded robot, or its :func:`whole_body_setup`.
    ``backend`` and ``tracking_tolerance_m`` [m] are those of :class:`SimulationOptions` (full mode: compiled kernels or
    Python; the run's verdict). ``limits`` (full mode): the robot's limits, ``"urdf"`` for those of its URDF
    (:func:`mobman.description.limits.urdf_limits`), or None; ``limit_handling``: "qp" (the limited
    law) or "clip" (the unconstrained law, its torques clipped by the actuators). ``plant``, ``actuation``,
    ``sensing`` (full mode): the plant ("exact" or "mujoco"), the torque or velocity interface and what the
    controller measures. ``world``, ``avoidance``, ``clearance`` (full mode): obstacles, checked at the start pose
    and kept clear of unless ``avoidance`` is False, with the margins of ``clearance``. The fields are those of
    :class:`mobman.sim.spec.LawSpec`, :class:`mobman.sim.spec.PlantSpec` and :class:`mobman.sim.spec.RunSpec`;
    every rule about which of them combine is checked when the spec is made (:func:`mobman.sim.spec.check_spec`).
    ``radius_m`` and ``center_m`` shape the circle (:func:`named_path`); ``path``: an own path instead of the named
    one (e.g. :func:`mobman.studies.path_files.load_path_file`), ``path_name`` then naming it in the record.
    ``orientation`` (full mode): the hand's orientation, "free", "level" (a tool axis held up) or "fixed"
    (:mod:`mobman.studies.hand_orientation`), with ``tool_axis`` in the hand frame (default: the axis closest to up at
    the start). ``planner`` (full mode, a limited law): the platform's receding-horizon planner
    (:class:`mobman.planning.PlannerOptions`), whose plan Pr follows; None: none.
    """
    setup = robot if isinstance(robot, WholeBodySetup) else whole_body_setup(robot)
    if mode not in MODES:
        raise InputError(f"mode must be 'paper' or 'full', got {mode!r}")
    start = setup.robot.neutral_coordinates(arm=setup.preferred.arm_q)
    task = orientation_task(orientation, hand_rotation(setup.robot, start), tool_axis=tool_axis)
    if task is not None and mode == "full" and setup.ee_dims == 3:  # a posture away from wrist singularities
        wrist = wrist_regularity(setup.robot, setup.robot.create_data(), setup.robot.configuration(start), task)
        if wrist < MIN_WRIST_REGULARITY:
            pref = preferred_configuration(setup.robot, start_arm_q=setup.preferred.arm_q, orientation=task)
            setup = replace(setup, preferred=pref)
            start = setup.robot.neutral_coordinates(arm=pref.arm_q)
    if path is None:
        path = named_path(path_name, setup.start_point(), speed_m_s=speed_m_s, seed=seed, radius_m=radius_m,
                          center_m=center_m)  # fmt: skip
    path = oriented_path(path, orientation, task, hand_rotation(setup.robot, start))
    opts = SimulationOptions(
        duration_s=duration_s, control_rate_hz=control_rate_hz, progress=progress, log_every=log_every,
        backend=backend, tracking_tolerance_m=tracking_tolerance_m,
    )  # fmt: skip
    label = RunLabel(
        case=f"{setup.label}_{path_name}_{mode}",
        title=run_title(
            f"{setup.robot.name}, {path_name} path, {mode} mode",
            mode,
            limits=limits,
            plant=plant,
            actuation=actuation,
            sensing=sensing,
            world=world,
            avoidance=avoidance,
            orientation=orientation,
            planner=planner is not None,
        ),
        path=path_name,
        platform_outline_m=platform_outline(PaperRobotParameters()).tolist() if setup.label == "paper" else None,
    )
    full = mode == "full"
    law = LawSpec(
        setup.preferred.reference_point_m,
        preferred_arm_q=setup.preferred.arm_q if full else None,
        ee_dims=setup.ee_dims if full else None,
        compensation=compensation,
        coordination=coordination,
        limits=urdf_limits(setup.robot) if limits == "urdf" else limits,
        limit_handling=limit_handling,
        world=world,
        avoidance=avoidance,
        clearance=clearance,
        orientation=task,
        planner=planner,
    )  # fmt: skip; paper mode: check_spec refuses what it does not take, naming it
    return RunSpec(
        setup.robot, path, law, mode=mode, plant=PlantSpec(plant), actuation=actuation or ActuationOptions(),
        sensing=sensing or SensingOptions(), options=opts, label=label,
        initial_coords=None if full else start,
    )  # fmt: skip


def run_title(
    head: str,
    mode: Mode,
    *,
    limits: object = None,
    plant: PlantKind = "exact",
    actuation: ActuationOptions | None = None,
    sensing: SensingOptions | None = None,
    world: World | None = None,
    avoidance: bool = True,
    orientation: str = "free",
    planner: bool = False,
) -> str:
    """A run's title: ``head`` (robot, path, mode), then the full-mode options that change the physics.

    The limits (or none), the plant (MuJoCo), the velocity interface, the sensing (odometry, noise), the
    obstacles (avoided or only measured), the hand's orientation task and the planner, so that figures of different
    runs do not look alike.
    """
    if mode != "full":
        return head
    parts = ["URDF limits" if limits is not None else "no limits"]
    if plant != "exact":
        parts.append(f"{'MuJoCo' if plant == 'mujoco' else plant} plant")
    if actuation is not None and actuation.mode == "velocity":
        parts.append("velocity interface")
    if sensing is not None and sensing.describe() != "exact":
        parts.append("odometry" if sensing.odometry else "sensing " + sensing.describe())
    if world is not None and world.obstacles:
        n = len(world.obstacles)
        parts.append(f"{n} obstacle{'s' if n > 1 else ''}" + ("" if avoidance else " (not avoided)"))
    if orientation != "free":
        parts.append("hand level" if orientation == "level" else "hand orientation fixed")
    if planner:
        parts.append("planner")
    return f"{head}; {', '.join(parts)}"


def build_named(*args: Any, **kwargs: Any) -> Simulation:
    """One coordinated run of a robot on a named path, in paper or full mode, built: ``build(named_spec(...))``.

    Same arguments as :func:`named_spec`; :func:`run_named` runs it.
    """
    return build(named_spec(*args, **kwargs))


build_named.__signature__ = inspect.signature(named_spec).replace(return_annotation="Simulation")  # type: ignore[attr-defined]
build_named.__doc__ = (build_named.__doc__ or "") + "\n\n" + (named_spec.__doc__ or "").split("\n\n", 1)[1]


#: One coordinated run of a robot on a named path, in paper or full mode: ``build_named(...).run()`` (same
#: arguments).
run_named = build_and_run(build_named)
run_named.__module__ = __name__
run_named.__name__ = run_named.__qualname__ = "run_named"
run_named.__doc__ = "Run a named scenario: ``build_named(...).run()``.\n\n" + (build_named.__doc__ or "")
