"""One run, specified: :class:`RunSpec` and its blocks, every rule about which choices combine checked in one place.

A run is made of blocks: the robot, the end effector's path, the law (:class:`LawSpec`: Pr, gains, the limits and
how they are handled, the obstacles and whether they are avoided), the plant (:class:`PlantSpec`: mobman's exact
reduced dynamics or MuJoCo), the faults (:class:`mobman.sim.faults.Faults`: sensor noise, torque saturation,
payload, wrong wheel radius), what the controller senses (:class:`mobman.sim.sensing.SensingOptions`), the
actuation interface with its delay (:class:`mobman.sim.actuation.ActuationOptions`), the options of the run and of
its log (:class:`mobman.sim.options.SimulationOptions`) and the caller's labels
(:class:`mobman.sim.record.RunLabel`). A :class:`RunSpec` holds them, frozen; building it checks every rule about
which of them combine (:func:`check_spec`) before any work is done, with an :class:`mobman.errors.InputError` whose
``{keyword}`` fields name the options, so that the API and the command line each say it in their own words.

:func:`build` turns a spec into a :class:`mobman.sim.runner.Simulation` (its parts can be inspected before it
runs), :func:`simulate` builds and runs it. The API (:func:`mobman.sim.full_loop.build_full_mode`,
:func:`mobman.sim.paper_loop.build_paper_mode`), the named scenarios of :mod:`mobman.studies.scenarios` and through
them the command line, the studies and the sweeps all make a spec.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman._validation import finite_array
from mobman.control.clearance import ClearanceOptions
from mobman.control.constrained import LimitOptions
from mobman.control.gains import Gains
from mobman.control.whole_body import COMPENSATIONS, COORDINATIONS, Compensation, Coordination, CoordinationGains
from mobman.core.distances.floor import footprint_clearance
from mobman.core.distances.parts import robot_footprint
from mobman.core.model import MobileManipulator
from mobman.core.orientation import OrientationTask
from mobman.core.planar_arm import PlanarTwoLinkArm
from mobman.description.limits import RobotLimits
from mobman.description.obstacles import World
from mobman.errors import InputError
from mobman.paths import PathSource
from mobman.planning.ocp import PlannerOptions
from mobman.robot.interface import check_robot
from mobman.sim.actuation import ActuationOptions
from mobman.sim.choices import (
    LIMIT_HANDLINGS,
    MODES,
    PLANTS,
    ROBOT_PLANT,
    START_CLEARANCE_MARGIN_M,
    LimitHandling,
    Mode,
    PlantKind,
)  # fmt: skip
from mobman.sim.faults import Faults
from mobman.sim.options import SimulationOptions
from mobman.sim.record import RunLabel
from mobman.sim.sensing import SensingOptions


@dataclass(frozen=True, eq=False)
class LawSpec:
    """The control law of a run.

    Attributes:
        reference_point_m: Pr (x, y) in the platform frame [m].
        gains: paper mode: Kp, Kd of eq. (23) (:class:`mobman.control.gains.Gains`, default 4, 4); full mode:
            :class:`mobman.control.whole_body.CoordinationGains` (default its defaults).
        preferred_arm_q: full mode: the arm posture of maximum manipulability, held in the null space when the arm
            is redundant and the start posture by default [rad or m per arm joint] (required there).
        ee_dims: full mode: 2 or 3 end-effector rows (default: 2 for a planar arm whose joints all turn about z,
            else 3).
        compensation: full mode: the coupling the torque law uses ("full", "platform", "arm", "none").
        coordination: full mode: "arm_leads" or "seed" (:mod:`mobman.control.whole_body`).
        weight: W of the weighted least-norm inverse, (n_nu, n_nu) SPD (default I).
        limits: the robot's limits (:func:`mobman.description.limits.urdf_limits`); the actuators then saturate
            at their efforts and the law keeps every limit (``limit_handling="qp"``) or its torques are clipped
            (``"clip"``). None: no limits.
        limit_handling: "qp" or "clip".
        limit_options: weights and barrier rates of the limited law's QP.
        world: the obstacles around the robot.
        avoidance: with ``world``, whether the law keeps its clearances (False: the world is recorded only).
        clearance: margins, influences and barrier rates of the clearance rows (with an avoiding world).
        orientation: full mode: the hand's orientation task (:class:`mobman.core.orientation.OrientationTask`), whose
            target each path sample gives (a pose path, :mod:`mobman.pose_paths`); None: the orientation free.
        planner: full mode, torque interface, a limited law: the platform's receding-horizon planner
            (:class:`mobman.planning.PlannerOptions`; :mod:`mobman.planning`), whose plan Pr follows; the detour of
            Pr's target is then off and the clearance rows stay. None: no planner (the default).
    """

    reference_point_m: ArrayLike
    gains: Gains | CoordinationGains | None = None
    preferred_arm_q: ArrayLike | None = None
    ee_dims: int | None = None
    compensation: Compensation = "full"
    coordination: Coordination = "arm_leads"
    weight: Any = None
    limits: RobotLimits | None = None
    limit_handling: LimitHandling = "qp"
    limit_options: LimitOptions | None = None
    world: World | None = None
    avoidance: bool = True
    clearance: ClearanceOptions | None = None
    orientation: OrientationTask | None = None
    planner: PlannerOptions | None = None

    def __post_init__(self) -> None:
        if self.planner is not None and not isinstance(self.planner, PlannerOptions):
            raise InputError(f"planner must be a mobman.planning.PlannerOptions, got {self.planner!r}")
        if self.orientation is not None and not isinstance(self.orientation, OrientationTask):
            raise InputError(f"orientation must be a mobman.core.orientation.OrientationTask, got {self.orientation!r}")
        pr = finite_array("reference_point_m", self.reference_point_m, (2,))
        object.__setattr__(self, "reference_point_m", (float(pr[0]), float(pr[1])))
        if self.preferred_arm_q is not None:
            pref = finite_array("preferred_arm_q", self.preferred_arm_q)
            object.__setattr__(self, "preferred_arm_q", tuple(float(v) for v in pref.ravel()))

    @property
    def avoids(self) -> bool:
        """Whether the law keeps clearances to the world's obstacles."""
        return self.world is not None and self.avoidance is True


@dataclass(frozen=True)
class PlantSpec:
    """What is simulated.

    Attributes:
        kind: "exact" (mobman's reduced dynamics, RK4), "mujoco" (:mod:`mobman.sim.mujoco`) or "robot" (``robot``).
        mujoco: options of the MuJoCo model (``mobman.sim.mujoco.MujocoOptions``; its time step is set to the
            control period over the run's substeps).
        robot: with kind "robot": any plant behind the public robot interface (:class:`mobman.robot.Robot`, e.g.
            :class:`mobman.sim.simulated_robot.SimulatedRobot` or a user's own); the run's interface is the robot's,
            its control period the period the robot advances by.
    """

    kind: PlantKind = "exact"
    mujoco: Any = None
    robot: Any = None


@dataclass(frozen=True, eq=False)
class RunSpec:
    """One run (module docstring); checked when it is made (:func:`check_spec`).

    Attributes:
        robot: the robot (the plant's; faults may change the plant's or the controller's copy).
        path: the end effector's path, sampled at the current time only.
        law: the law (:class:`LawSpec`).
        mode: "full" (the coupled model, the whole-body law) or "paper" (the seed's: kinematic arm, platform law).
        plant: the plant (:class:`PlantSpec`).
        faults: sensor noise, torque saturation, payload, wrong wheel radius.
        sensing: encoders, odometry and localization of the controller.
        actuation: torques or the velocity interface, and a delay.
        options: duration, control rate, logging, backend.
        initial_coords: minimal coordinates at t = 0 (default: the platform at the origin heading +X, the arm at
            its preferred posture); the robot starts at rest.
        label: the caller's names for the run (case, title, path), kept in its record.
    """

    robot: MobileManipulator
    path: PathSource
    law: LawSpec
    mode: Mode = "full"
    plant: PlantSpec = field(default_factory=PlantSpec)
    faults: Faults = field(default_factory=Faults)
    sensing: SensingOptions = field(default_factory=SensingOptions)
    actuation: ActuationOptions = field(default_factory=ActuationOptions)
    options: SimulationOptions = field(default_factory=SimulationOptions)
    initial_coords: ArrayLike | None = None
    label: RunLabel = field(default_factory=RunLabel)

    def __post_init__(self) -> None:
        if self.initial_coords is not None:
            coords = finite_array("initial_coords", self.initial_coords, (self.robot.nv,))
            object.__setattr__(self, "initial_coords", tuple(float(v) for v in coords))
        check_spec(self)

    def replace(self, **changes: Any) -> RunSpec:
        """A copy with ``changes`` (fields of :class:`RunSpec`, or of its law as ``law_<field>``), checked again."""
        law_changes = {k[len("law_") :]: changes.pop(k) for k in list(changes) if k.startswith("law_")}
        if law_changes:
            changes["law"] = dataclasses.replace(self.law, **law_changes)
        return dataclasses.replace(self, **changes)

    def start_coords(self) -> FloatArray:
        """The minimal coordinates at t = 0 [m, rad].

        :attr:`initial_coords`, else the platform at the origin heading +X with the arm at its preferred posture (paper
        mode: the seed's arm's preferred configuration).
        """
        if self.initial_coords is not None:
            return np.array(self.initial_coords)
        pref = self.law.preferred_arm_q
        if pref is None and self.mode == "paper":  # the seed's arm at its preferred configuration
            return self.robot.neutral_coordinates(arm=PlanarTwoLinkArm.from_robot(self.robot).preferred_configuration())
        return self.robot.neutral_coordinates(arm=None if pref is None else np.array(pref))

    def ee_dims(self) -> int:
        """The end effector's rows: :attr:`LawSpec.ee_dims`, else 2 for a planar arm and 3 otherwise."""
        if self.law.ee_dims is not None:
            return self.law.ee_dims
        return 2 if self.robot.arm_is_planar() else 3


def check_spec(spec: RunSpec) -> None:
    """Check every rule about which choices of ``spec`` combine, before any work.

    A broken rule raises an :class:`InputError` naming the option (as ``{keyword}`` fields, so that the command line can
    name its flags).
    """
    _check_types(spec)
    if spec.mode not in MODES:
        raise InputError(f"mode must be one of {MODES}, got {spec.mode!r}")
    if spec.mode == "paper":
        _check_paper(spec)
    else:
        _check_full(spec)


def _check_types(spec: RunSpec) -> None:
    """The blocks are the objects they should be."""
    expected = {
        "law": LawSpec, "plant": PlantSpec, "faults": Faults, "sensing": SensingOptions,
        "actuation": ActuationOptions, "options": SimulationOptions, "label": RunLabel,
        "robot": MobileManipulator,
    }  # fmt: skip
    for name, kind in expected.items():
        if not isinstance(getattr(spec, name), kind):
            raise InputError(f"{name} must be a {kind.__module__}.{kind.__name__}, got {getattr(spec, name)!r}")
    law = spec.law
    if law.world is not None and not isinstance(law.world, World):
        raise InputError(f"world must be a mobman.description.obstacles.World, got {law.world!r}")
    if law.limits is not None and not isinstance(law.limits, RobotLimits):
        raise InputError(f"limits must be a mobman.description.limits.RobotLimits, got {law.limits!r}")
    if law.clearance is not None and not isinstance(law.clearance, ClearanceOptions):
        raise InputError(f"clearance must be a mobman.control.clearance.ClearanceOptions, got {law.clearance!r}")
    if law.limit_options is not None and not isinstance(law.limit_options, LimitOptions):
        raise InputError(f"limit_options must be a mobman.control.constrained.LimitOptions, got {law.limit_options!r}")
    if not isinstance(law.avoidance, bool):
        raise InputError(f"avoidance must be True or False, got {law.avoidance!r}")


def _check_paper(spec: RunSpec) -> None:
    """Paper mode: the seed's planar two-link arm and platform law, nothing of full mode."""
    robot, law = spec.robot, spec.law
    if not (robot.n_arm == 2 and robot.arm_is_planar()):
        raise InputError(
            f"paper mode needs the planar two-link arm of the paper robot, and {robot.name} has "
            f"{robot.n_arm} arm joints not all about the vertical; run it in full mode"
        )
    if law.gains is not None and not isinstance(law.gains, Gains):
        raise InputError(f"paper mode's gains are a mobman.control.gains.Gains, got {law.gains!r}")
    full_only = {
        "limits": law.limits is not None, "world": law.world is not None, "plant": spec.plant != PlantSpec(),
        "actuation": spec.actuation != ActuationOptions(), "sensing": spec.sensing != SensingOptions(),
        "faults": spec.faults != Faults(), "weight": law.weight is not None, "ee_dims": law.ee_dims is not None,
        "compensation": law.compensation != "full", "coordination": law.coordination != "arm_leads",
        "orientation": law.orientation is not None, "planner": law.planner is not None,
    }  # fmt: skip
    given = [name for name, set_ in full_only.items() if set_]
    if given:
        named = ", ".join("{" + name + "}" for name in given)  # spelled as the caller's flags where it has them
        raise InputError(f"{named} {'applies' if len(given) == 1 else 'apply'} to full mode only (paper mode runs "
                         "the seed's law as it is)", options=dict.fromkeys(given))  # fmt: skip


def _check_full(spec: RunSpec) -> None:
    """Full mode: the whole-body law's choices, the plant, the interface, the limits and the obstacles."""
    robot, law, actuation = spec.robot, spec.law, spec.actuation
    if robot.n_arm == 0:
        raise InputError(f"{robot.name} has no arm joints to coordinate")
    if law.preferred_arm_q is None:
        raise InputError("full mode needs the arm's preferred posture (preferred_arm_q)")
    finite_array("preferred_arm_q", law.preferred_arm_q, (robot.n_arm,))
    if law.gains is not None and not isinstance(law.gains, CoordinationGains):
        raise InputError(f"full mode's gains are a mobman.control.whole_body.CoordinationGains, got {law.gains!r}")
    if spec.ee_dims() not in (2, 3):
        raise InputError(f"ee_dims must be 2 or 3, got {spec.ee_dims()}")
    if law.orientation is not None and spec.ee_dims() != 3:
        raise InputError(f"the hand's orientation needs its spatial position, and {robot.name}'s end effector is "
                         "planar (ee_dims 2): leave {orientation}", options={"orientation": "free"})  # fmt: skip
    if law.compensation not in COMPENSATIONS:
        raise InputError(f"compensation must be one of {COMPENSATIONS}, got {law.compensation!r}")
    if law.coordination not in COORDINATIONS:
        raise InputError(f"coordination must be one of {COORDINATIONS}, got {law.coordination!r}")
    if law.limit_handling not in LIMIT_HANDLINGS:
        raise InputError(f"limit_handling must be one of {LIMIT_HANDLINGS}, got {law.limit_handling!r}")
    if spec.plant.kind == ROBOT_PLANT:
        _check_robot_plant(spec)
    elif spec.plant.kind not in PLANTS:
        raise InputError(f"plant must be one of {PLANTS}, got {spec.plant.kind!r}")
    elif spec.plant.robot is not None:
        raise InputError("a robot object is the plant of kind 'robot' (PlantSpec('robot', robot=...))")
    if actuation.mode == "velocity" and law.compensation != "full":
        raise InputError(
            "the velocity interface's law has no coupling terms to choose: keep {compensation} or choose {actuation}",
            options={"compensation": "full", "actuation": "torque"},
        )
    limited_qp = law.limits is not None and law.limit_handling == "qp"
    if (limited_qp or law.avoids) and law.compensation != "full" and actuation.mode == "torque":
        raise InputError("the limited law needs {compensation}", options={"compensation": "full"})
    if actuation.base_profile is not None and actuation.mode == "torque" and not (limited_qp or law.avoids):
        raise InputError(
            "in the torque interface the base profile enters the limited law's QP: give {limits} (handled by "
            "{limit_handling})",
            options={"limits": "urdf", "limit_handling": "qp"},
        )
    if law.limit_handling != "qp" and law.limits is None:
        raise InputError("{limit_handling} applies to a run with limits: give {limits} too",
                         options={"limit_handling": law.limit_handling, "limits": "urdf"})  # fmt: skip
    if actuation.delay_periods and actuation.delay_periods >= spec.options.n_steps:
        raise InputError(
            f"an actuation delay of {actuation.delay_periods} periods is as long as the run ({spec.options.n_steps} "
            "periods): no command would act; shorten {delay_periods} or lengthen {duration_s}",
            options={"delay_periods": None, "duration_s": None},
        )
    if actuation.drives is not None:
        _check_drives(spec)
    if spec.faults.command_loss_s and actuation.mode != "velocity":
        raise InputError("a lost command path (command_loss_s) is a fault of the velocity interface: choose "
                         "{actuation}", options={"actuation": "velocity"})  # fmt: skip
    if law.clearance is not None and not law.avoids:
        raise InputError("clearance applies to a run that avoids obstacles: give world= (and avoidance=True)")
    if law.planner is not None and actuation.mode == "torque" and not (limited_qp or law.avoids):
        raise InputError("the planner leads a limited law: give {limits} (handled by {limit_handling}) or a world "
                         "to avoid", options={"limits": "urdf", "limit_handling": "qp"})  # fmt: skip
    if law.avoids:
        check_avoidance(law.limits is not None, law.limit_handling)
        check_start_clearance(robot, law.world, spec.start_coords())  # type: ignore[arg-type]
    elif law.world is not None:
        check_start_clearance(robot, law.world, spec.start_coords())


def _check_robot_plant(spec: RunSpec) -> None:
    """A robot behind the public interface: it implements it, its interface is the run's, mobman simulates no fault."""
    robot = check_robot(spec.plant.robot)
    if robot.interface != spec.actuation.mode:
        raise InputError(f"the robot takes the {robot.interface} interface: choose {{actuation}}",
                         options={"actuation": robot.interface})  # fmt: skip
    if spec.faults != Faults():
        raise InputError("faults are simulated in mobman's plants; a robot behind the interface has its own")
    if spec.plant.mujoco is not None:
        raise InputError("MuJoCo options are for the MuJoCo plant, not for a robot behind the interface")
    if spec.actuation.delay_periods or spec.actuation.command_period != 1:
        raise InputError(
            "a robot behind the interface brings its own delays and drive loops: keep {delay_periods} and "
            "{command_period} (its control period is the period it advances by)",
            options={"delay_periods": "0", "command_period": "1"},
        )


def _check_drives(spec: RunSpec) -> None:
    """The drive profile is the MuJoCo plant's, or a robot's behind the interface (the law assumes it), given once."""
    drives = spec.actuation.drives
    assert drives is not None
    if spec.plant.kind not in ("mujoco", ROBOT_PLANT):  # a robot's: the drives its law takes (its limits, its lag)
        raise InputError(
            "the drive profile builds the MuJoCo plant's joints: choose {plant} (mobman's exact plant has the URDF's "
            "links alone)",
            options={"plant": "mujoco"},
        )
    given = getattr(spec.plant.mujoco, "drives", None)
    if given is not None and given != drives:
        raise InputError("the drives are given twice (the actuation's and the MuJoCo options'): give them once")
    drives.arrays(spec.robot)  # every joint it names is one of the robot's


def check_avoidance(limited: bool, limit_handling: str) -> None:
    """Refuse the choices under which the clearances cannot enter the limited law's QP.

    That is limits (``limited``) handled otherwise than by the QP; the :class:`InputError` names the option as a
    ``{keyword}`` field. Both interfaces keep clearances: the torque law's rows (C1 of
    :mod:`mobman.control.clearance`) and the velocity law's (:mod:`mobman.control.rows.command_clearances`).
    """
    if limited and limit_handling != "qp":
        raise InputError("obstacle avoidance needs {limit_handling}", options={"limit_handling": "qp"})


def check_start_clearance(robot: MobileManipulator, world: World, coords: FloatArray) -> None:
    """Raise :class:`InputError` naming the first obstacle of ``world`` too close to ``robot``'s footprint at the start.

    Too close: its floor shape is closer than :data:`START_CLEARANCE_MARGIN_M` [m] to the platform footprint
    (:func:`mobman.core.distances.parts.robot_footprint`) at the minimal coordinates ``coords``.
    """
    if not isinstance(world, World):
        raise InputError(f"world must be a mobman.description.obstacles.World, got {world!r}")
    if not world.obstacles:
        return
    footprint = robot_footprint(robot)
    for i, obstacle in enumerate(world.obstacles):
        d = footprint_clearance(footprint, coords[:3], obstacle)
        if d < START_CLEARANCE_MARGIN_M:
            raise InputError(
                f"obstacle {i} ({obstacle.kind} at {obstacle.center_m}) overlaps the platform footprint at the "
                f"start pose (signed distance {d:.3f} m)"
            )
