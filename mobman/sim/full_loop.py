"""Whole-body coordination on the coupled model (arm and platform), through torques or a velocity interface.

The plant is the full reduced dynamics of the robot (arm and platform coupled), or an independent MuJoCo model of it,
driven by :class:`mobman.control.WholeBodyController` through torques or through a velocity interface.

Each control period the path is read at the current time only; the sensor (:mod:`mobman.sim.sensing`)
turns the plant's true state into the controller's estimate; the law computes the actuator torques
(in velocity mode: joint-rate commands, which the drives' velocity servo turns into torques), clipped
at the actuators' efforts when they saturate; the sample is logged with the true outputs and the
estimate; the plant advances one period with the torques held (one period later with an actuation
delay).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman.backends.native.distances import NativeDistanceModel
from mobman.control.clearance import ClearanceOptions
from mobman.control.constrained import LimitedWholeBodyController, LimitOptions
from mobman.control.velocity import twist_from_wheels
from mobman.control.whole_body import Compensation, Coordination, CoordinationGains, WholeBodyController
from mobman.core.distances.model import DistanceModel
from mobman.core.distances.parts import robot_footprint
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.core.orientation import OrientationTask, hand_angle_errors
from mobman.core.outputs import OutputMap
from mobman.core.preferred import manipulability
from mobman.description.drive_profile import DriveProfile
from mobman.description.limits import RobotLimits, urdf_limits
from mobman.description.obstacles import World
from mobman.paths import PathSource, checked_sample
from mobman.planning.planner import PlatformPlanner, platform_planner
from mobman.sim.actuation import ActuationOptions, Drive, VelocityDrive, make_drive, make_velocity_law
from mobman.sim.choices import START_CLEARANCE_MARGIN_M, LimitHandling, PlantKind
from mobman.sim.faults import Faults, plant_robot, torque_limits
from mobman.sim.feasibility import warn_infeasible
from mobman.sim.law_block import implementation, law_backend, law_block
from mobman.sim.logs import RowRecorder, named_log
from mobman.sim.options import SimulationOptions
from mobman.sim.plants import Plant, make_plant, refused_step
from mobman.sim.record import Backends, RunInfo, RunLabel, record_for
from mobman.sim.robot_plant import RateDrive, RobotPlant
from mobman.sim.runner import Simulation, Step
from mobman.sim.sensing import SensingOptions, Sensor
from mobman.sim.spec import LawSpec, PlantSpec, RunSpec
from mobman.sim.start_state import check_start_clearances, check_start_positions


@dataclasses.dataclass(frozen=True)
class _FullParts:
    """What the full-mode step needs besides the :class:`Simulation`'s own parts."""

    path: PathSource
    dims: int
    truth: OutputMap
    limits: FloatArray | None
    drive: Drive
    estimated: bool
    delay_periods: int
    relaxed: bool
    oriented: bool
    planner: PlatformPlanner | None = None


def build_full_mode(
    robot: MobileManipulator,
    path: PathSource,
    reference_point_m: ArrayLike,
    *,
    preferred_arm_q: ArrayLike,
    ee_dims: int | None = None,
    gains: CoordinationGains | None = None,
    compensation: Compensation = "full",
    coordination: Coordination = "arm_leads",
    weight: ArrayLike | None = None,
    initial_coords: FloatArray | None = None,
    options: SimulationOptions | None = None,
    faults: Faults | None = None,
    limits: RobotLimits | None = None,
    limit_handling: LimitHandling = "qp",
    limit_options: LimitOptions | None = None,
    plant: PlantKind = "exact",
    actuation: ActuationOptions | None = None,
    sensing: SensingOptions | None = None,
    mujoco: Any = None,
    label: RunLabel | None = None,
    world: World | None = None,
    avoidance: bool = True,
    clearance: ClearanceOptions | None = None,
    orientation: OrientationTask | None = None,
) -> Simulation:
    """Whole-body coordination on the coupled model, built: inspect its parts, then call :meth:`Simulation.run`.

    The plant is the full reduced dynamics of ``robot`` (arm and platform coupled) or its MuJoCo
    model; inputs are the wheel and arm torques, or their rates through the velocity interface. The
    end effector tracks ``path``; Pr tracks the end effector.

    Args:
        robot: any mobile manipulator with arm joints.
        path: end-effector path, sampled at the current time only; its dimension is ``ee_dims``.
        reference_point_m: Pr (x, y) in the platform frame [m].
        preferred_arm_q: the arm posture of maximum manipulability (see :mod:`mobman.core.preferred`);
            held in the null space when the arm is redundant, and the start posture by default.
        ee_dims: 2 or 3 (default: 2 for a planar arm whose joints all turn about z, else 3).
        gains: :class:`CoordinationGains`.
        compensation: coupling used by the torque law ("full", "platform", "arm", "none").
        coordination: the division of labour, "arm_leads" (default: the arm tracks the path, Pr follows
            the end effector on its own gains) or "seed" (see :mod:`mobman.control.whole_body`).
        weight: W of the weighted least-norm inverse (default I).
        initial_coords: minimal coordinates at t = 0 (default: platform at the origin heading +X,
            arm at ``preferred_arm_q``); the robot starts at rest.
        options: duration, rate, logging.
        faults: sensor noise, torque saturation, payload, wrong wheel radius (:mod:`mobman.sim.faults`);
            the log holds the true state and the torques actually applied.
        limits: the robot's limits (:func:`mobman.description.limits.urdf_limits`). The plant's actuators
            then saturate at their efforts, and the law respects every limit (``limit_handling="qp"``,
            :class:`mobman.control.constrained.LimitedWholeBodyController`) or is left unconstrained
            (``"clip"``: the actuators clip its torques). None: no limits anywhere (the default).
        limit_handling: "qp" or "clip" (with ``limits``).
        limit_options: weights and barrier rate of the QP (:class:`mobman.control.constrained.LimitOptions`).
        plant: "exact" (mobman's reduced dynamics, the default) or "mujoco" (:mod:`mobman.sim.mujoco`).
        actuation: torque (the default) or velocity interface, and an actuation delay
            (:class:`mobman.sim.actuation.ActuationOptions`).
        sensing: encoders, odometry, localization (:class:`mobman.sim.sensing.SensingOptions`; default exact).
        mujoco: options of the MuJoCo model (``mobman.sim.mujoco.MujocoOptions``; its time step is
            set to the control period over ``options.substeps``).
        label: the caller's names for the run (case, title, path; :class:`mobman.sim.record.RunLabel`), kept in
            its record.
        world: obstacles around the robot (:class:`mobman.description.obstacles.World`). Recorded in the run's
            record (:attr:`RunInfo.world`, and :attr:`RunInfo.world_start_margin_m`, the start check's margin). Refused
            (:class:`InputError` naming the obstacle) when an obstacle's floor shape is closer than
            :data:`START_CLEARANCE_MARGIN_M` to the platform footprint at the start pose.
        avoidance: with ``world``, whether the law keeps its clearances: the obstacles' and the arm's own
            distances become rows of the limited law's QP (:mod:`mobman.control.clearance`; torque interface
            and ``limit_handling="qp"``; without ``limits`` the QP holds the clearance rows alone). False:
            the world is recorded only.
        clearance: margins, influence and barrier rate of those rows (default
            :class:`mobman.control.clearance.ClearanceOptions`); recorded in the run's record
            (:attr:`RunInfo.clearance`).
        orientation: the hand's orientation task (:class:`mobman.core.orientation.OrientationTask`; ``path`` a pose
            path, :mod:`mobman.pose_paths`), or None (the orientation free).
    """
    spec = RunSpec(
        robot, path,
        LawSpec(
            reference_point_m, gains=gains, preferred_arm_q=preferred_arm_q, ee_dims=ee_dims, compensation=compensation,
            coordination=coordination, weight=weight, limits=limits, limit_handling=limit_handling,
            limit_options=limit_options, world=world, avoidance=avoidance, clearance=clearance, orientation=orientation,
        ),
        mode="full", plant=PlantSpec(plant, mujoco), faults=faults or Faults(), sensing=sensing or SensingOptions(),
        actuation=actuation or ActuationOptions(), options=options or SimulationOptions(),
        initial_coords=initial_coords, label=label or RunLabel(),
    )  # fmt: skip
    return build_full(spec)


def build_full(spec: RunSpec) -> Simulation:
    """The full-mode simulation of ``spec`` (checked when it was made, :func:`mobman.sim.spec.check_spec`).

    Built from its blocks: the plant, the law (reference and implementation), the drive, the sensor, the recorder, the
    record.
    """
    robot, law_spec, opts, faults = spec.robot, spec.law, spec.options, spec.faults
    actuation, sensing = spec.actuation, spec.sensing
    dims = spec.ee_dims()
    pr_platform = np.array(law_spec.reference_point_m)
    limits = law_spec.limits
    sim_plant = _make_plant(plant_robot(robot, faults), spec.plant, opts, actuation.drives)
    controller, reference, law, clearance, distances = law_block(spec, sim_plant)
    # the limited laws' relaxations are logged (the velocity interface's law is always the limited one)
    relaxed = isinstance(reference, LimitedWholeBodyController) or actuation.mode == "velocity"
    coords0 = spec.start_coords()
    if isinstance(sim_plant, RobotPlant) and spec.initial_coords is None:  # a robot starts where it is
        coords0 = sim_plant.layout.coordinates(sim_plant.robot.read())[0]
    if law_spec.limit_handling == "qp" or actuation.mode == "velocity":  # laws that keep the positions
        check_start_positions(robot, coords0, limits)
    if distances is not None:
        check_start_clearances(distances, robot, coords0, clearance or ClearanceOptions())
    # a path beyond the arm's heights or the wheels' speed, a hand that starts too far from its target orientation
    warn_infeasible(robot, spec.path, opts.duration_s, start_coords=coords0, orientation=law_spec.orientation)
    if actuation.base_profile is not None:
        drive_geometry = robot.drive
        actuation.base_profile.check_robot(drive_geometry.wheel_radius_m, 2.0 * drive_geometry.half_track_m, robot.name)
    limits_of_drives = limits
    if limits is None and actuation.mode == "velocity":
        limits_of_drives = urdf_limits(robot)  # the velocity interface's drives always have the URDF's limits
    efforts = _effort_limits(robot, faults, limits_of_drives)
    backend = law_backend(sim_plant, opts)
    if law_spec.planner is not None and actuation.mode == "velocity":  # the compiled velocity law takes no plan
        backend = "python"
    drive: Drive
    if isinstance(sim_plant, RobotPlant) and actuation.mode == "velocity":  # the robot has its own drives
        assert limits_of_drives is not None
        drive = RateDrive(
            make_velocity_law(
                controller,
                actuation,
                coords0,
                limits_of_drives,
                opts.dt_s,
                law_spec.limit_options,
                distances,
                clearance,
                backend=backend,
            ),
            sim_plant,
        )
    else:
        drive = make_drive(law, controller, actuation, coords0, limits_of_drives, opts.dt_s, law_spec.limit_options,
                           distances, clearance, backend=backend,
                           command_lost=faults.command_lost if faults.command_loss_s else None)  # fmt: skip
    sensor = Sensor(controller.robot, faults, sensing, opts.dt_s)
    estimated = not sensor.passthrough or spec.plant.kind != "exact"
    world = law_spec.world
    info = _full_info(
        robot, pr_platform, opts, spec.label, controller, sim_plant, law_spec.weight, dims, distances,
        implementation(law, reference, drive), faults=faults, limits=limits,
        limit_handling=law_spec.limit_handling if limits else None, plant=spec.plant.kind, actuation=actuation,
        sensing=sensing, world=world, world_start_margin_m=None if world is None else START_CLEARANCE_MARGIN_M,
        clearance=clearance, orientation=law_spec.orientation,
    )  # fmt: skip
    planner = None
    if law_spec.planner is not None:  # the platform's plan, which Pr follows (mobman.planning)
        footprint = distances.footprint if distances is not None else robot_footprint(robot)
        obstacles = () if world is None else world.obstacles
        planner = platform_planner(
            controller.robot, pr_platform, controller.preferred_arm_q, spec.path, obstacles, footprint,
            twist_from_wheels(controller.dynamics), actuation.base_profile, law_spec.planner,
            waits=not isinstance(sim_plant, RobotPlant),  # a robot's time goes on: the law never waits for a plan
            barrier=None if distances is None else (clearance or ClearanceOptions()).barrier_rate,
        )  # fmt: skip
    recorder = _recorder(robot, sim_plant, dims, opts, relaxed, estimated, actuation.mode, law_spec.orientation,
                         planner is not None)  # fmt: skip
    parts = _FullParts(spec.path, dims, _truth_outputs(controller, sim_plant, faults), efforts, drive, estimated,
                       actuation.delay_periods, relaxed, law_spec.orientation is not None, planner)  # fmt: skip
    return Simulation(
        mode="full", robot=robot, plant=sim_plant, controller=law, sensor=sensor, recorder=recorder, options=opts,
        info=info, initial_state=np.concatenate([coords0, np.zeros(robot.n_nu)]),  # (coords, nu) as one vector
        make_step=functools.partial(_make_full_step, parts), drive=drive, planner=planner,
    )  # fmt: skip


def _make_plant(robot: MobileManipulator, spec: PlantSpec, opts: SimulationOptions, drives: DriveProfile | None) -> Any:
    """The plant of ``spec`` on ``robot``: mobman's exact one, MuJoCo's (with ``drives``, if any), or a robot.

    The exact plant for the options' backend; the robot behind the public interface as a
    :class:`mobman.sim.robot_plant.RobotPlant`.
    """
    dynamics = ReducedDynamics(robot, "full")
    plant, mujoco = spec.kind, spec.mujoco
    if plant == "exact":
        return make_plant(dynamics, opts.backend)
    if plant == "robot":
        return RobotPlant(spec.robot, dynamics)
    from mobman.sim.mujoco import MujocoOptions, MujocoPlant  # optional: needs the mujoco package

    base = mujoco if mujoco is not None else MujocoOptions()
    base = dataclasses.replace(base, timestep_s=opts.dt_s / opts.substeps)
    if drives is not None:
        base = dataclasses.replace(base, drives=drives)
    return MujocoPlant(robot, base, dynamics=dynamics)


def _truth_outputs(controller: WholeBodyController, plant: Plant, faults: Faults) -> OutputMap:
    """The outputs as they really are: the controller's map, or the plant's when its model differs."""
    if faults == Faults():
        return controller.outputs
    outputs = controller.outputs
    return OutputMap(plant.dynamics.robot, outputs.outputs, plant.dynamics.S, hand_motion=outputs.hand_motion)


def _recorder(
    robot: MobileManipulator,
    plant: Plant,
    dims: int,
    opts: SimulationOptions,
    relaxed: bool,
    estimated: bool,
    mode: str,
    orientation: OrientationTask | None = None,
    planned: bool = False,
) -> RowRecorder:
    """The log's raw columns and their named log.

    The columns hold the hand's true and target rotations with an ``orientation`` task, the limited law's relaxation
    when ``relaxed``, the estimate and the platform's true twist when ``estimated``, the rate commands in velocity
    mode, and Pr's planned position and the plan's age when ``planned``.
    """
    columns = {"t": 1, "coords": robot.nv, "nu": robot.n_nu, "tau": robot.n_nu, "y": dims + 2, "ee_des": dims}
    columns.update({"ee_jacobian": dims * robot.n_arm, "sigma_min": 1})
    if orientation is not None:
        columns.update({"ee_rotation": 9, "ee_rotation_des": 9})
    if relaxed:
        columns.update(dict.fromkeys(RELAXATION_COLUMNS, 1))
    if estimated:
        columns.update({"pose_est": 3, "ee_est": dims, "twist": 3})
    if mode == "velocity":
        columns.update({"nu_cmd": robot.n_nu, "base_limited": 1, "base_stopped": 1})
    if planned:
        columns.update({"pr_plan": 2, "plan_age_s": 1})
    return RowRecorder(opts.n_logged, columns, functools.partial(_full_log, robot, plant.dynamics, dims, orientation))


def _full_info(
    robot: MobileManipulator,
    pr_platform: FloatArray,
    opts: SimulationOptions,
    label: RunLabel | None,
    controller: WholeBodyController,
    sim_plant: Plant,
    weight: ArrayLike | None,
    dims: int,
    distances: DistanceModel | None,
    law_backend: str,
    **entries: Any,
) -> RunInfo:
    """The record of a full-mode run about to start.

    What ``controller``, ``sim_plant`` and the law's ``distances`` (None: none) are, and the choices of ``entries``
    (fields of :class:`RunInfo`).
    """
    pref = controller.preferred_arm_q
    data = robot.create_data()
    distance_backend = None
    if distances is not None:
        distance_backend = "native" if isinstance(distances, NativeDistanceModel) else "python"
    integrator = None
    if sim_plant.backend == "mujoco":
        integrator = f"MuJoCo ({getattr(sim_plant, 'describe', lambda: 'soft contacts')()}), torques held"
    elif isinstance(sim_plant, RobotPlant):
        integrator = sim_plant.describe()
    return record_for(
        robot, "full", pr_platform, opts, label, integrator=integrator, gains=controller.gains,
        max_manipulability=manipulability(robot, data, robot.configuration(robot.neutral_coordinates(arm=pref)), dims),
        backends=Backends(sim_plant.backend, law_backend, distance_backend), compensation=controller.compensation,
        coordination=controller.coordination, ee_dims=dims, preferred_arm_q=pref.tolist(),
        redundant=controller.redundant, weight=None if weight is None else np.asarray(weight).tolist(), **entries,
    )  # fmt: skip


def _make_full_step(parts: _FullParts, sim: Simulation, near_singular: list[float]) -> Step:
    """The full-mode control period."""
    plant: Plant = sim.plant
    sensor: Sensor = sim.sensor
    robot, opts, drive = sim.robot, sim.options, parts.drive
    path, dims, truth, limits, estimated = parts.path, parts.dims, parts.truth, parts.limits, parts.estimated
    arm_v, s_matrix = robot.arm_v_indices, plant.dynamics.S
    plant.reset(sim.initial_state[: robot.nv], sim.initial_state[robot.nv :])  # (coords, nu) as one vector
    sensor.reset()
    drive.reset()
    configuration, plant_step, measure, state = plant.configuration, plant.step, sensor.measure, plant.state
    dt, n_steps, log_every, substeps = opts.dt_s, opts.n_steps, opts.log_every, opts.substeps
    sigma_warning, add_parts, own_truth = opts.sigma_warning, sim.recorder.add_parts, truth is drive.outputs
    relaxed, velocity, oriented = parts.relaxed, drive.mode == "velocity", parts.oriented
    rates = getattr(plant, "takes_rates", False)  # a robot behind the velocity interface takes the rate commands
    queue: list[FloatArray] = []

    held = drive.held if isinstance(drive, VelocityDrive) else None
    planner = parts.planner
    if planner is not None:
        planner.reset()
    no_plan = np.full(2, np.nan)

    def step(k: int, t: float) -> None:
        coords, nu = state()
        seen_coords, seen_nu = measure(coords, nu)
        logged = k % log_every == 0 or k == n_steps
        holding = None if held is None or logged else held(seen_nu)  # a period the drives hold: no law, no log
        if holding is None:
            target = checked_sample(path, t, dims)
            if planner is not None:  # Pr's planned motion now (the plan the planner's thread made last)
                target = target._replace(platform=planner.reference(t, seen_coords, seen_nu, target))
            q_seen = configuration(seen_coords)
            ctrl = drive.compute(q_seen, seen_nu, target, seen_coords)
        else:
            ctrl = holding
        tau = ctrl.tau if limits is None else np.clip(ctrl.tau, -limits, limits)
        if ctrl.sigma_min < sigma_warning:  # a held command's too: counted per period
            near_singular.append(t)
        if logged:
            q = q_seen if seen_coords is coords else configuration(coords)
            # the law saw the true state, now (a held velocity command's outputs are those of its period)
            fresh = not velocity or ctrl.fresh  # type: ignore[union-attr]
            exact = own_truth and seen_coords is coords and seen_nu is nu and fresh
            out = ctrl.outputs if exact else truth.evaluate(q, s_matrix.dot(nu))
            row: tuple[Any, ...] = (t, coords, nu, tau, out.y[: dims + 2], target.position,
                                    out.jacobian[:dims, arm_v].ravel(), ctrl.sigma_min)  # fmt: skip
            if oriented:  # the hand's true rotation and its target
                row += (out.hand.rotation.ravel(), target.orientation.rotation.ravel())  # type: ignore[union-attr]
            if relaxed:
                row += tuple(ctrl.relaxation)
            if estimated:
                row += (seen_coords[:3], ctrl.outputs.y[:dims], plant.base_twist())
            if velocity:
                row += (ctrl.nu_cmd, ctrl.base_limited, ctrl.base_stopped)  # type: ignore[union-attr]
            if planner is not None:
                plan = target.platform
                row += (no_plan if plan is None else plan.position, planner.plan_age_s(t))
            add_parts(row)
        if k < n_steps:
            applied = ctrl.nu_cmd if rates else tau  # type: ignore[union-attr]
            if parts.delay_periods and not velocity:  # the actuators apply the torques of delay_periods ago
                queue.append(tau)
                applied = queue.pop(0) if len(queue) > parts.delay_periods else queue[0]
            if not plant_step(applied, dt, substeps):  # refused, or an entry beyond DIVERGENCE_BOUND or NaN
                refused_step(plant, t, dt, sim.recorder, logged=logged)

    return step


#: Log columns of the limited law, one per field of :class:`mobman.control.constrained.Relaxation`.
RELAXATION_COLUMNS = (
    "limited", "ee_relaxation_m_s2", "pr_relaxation_m_s2", "soft_violation", "clearance_rows", "detour_m", "soft_kind",
    "orientation_relaxation",
)  # fmt: skip


def _effort_limits(robot: MobileManipulator, faults: Faults, limits: RobotLimits | None) -> FloatArray | None:
    """Where the plant's actuators saturate [N m or N], per joint of nu; None when they do not."""
    if limits is not None:
        return limits.joints.arrays()[0]
    return torque_limits(robot) if faults.torque_saturation else None


def _full_log(
    robot: MobileManipulator,
    plant: ReducedDynamics,
    dims: int,
    orientation: OrientationTask | None,
    raw: dict[str, FloatArray],
) -> dict[str, FloatArray]:
    """The named full-mode log from the raw columns, vectorized.

    With an ``orientation`` task: ``ee_rotation`` and ``ee_rotation_des``, (n, 3, 3), and ``orientation_error_rad``, the
    tool axis's tilt from its target or the rotation's angle from its target (:func:`hand_angle_errors`).
    """
    coords, nu, y = raw["coords"], raw["nu"], raw["y"]
    n = len(raw["t"])
    jac = raw["ee_jacobian"].reshape(n, dims, robot.n_arm)
    gram_det = np.linalg.det(jac @ jac.transpose(0, 2, 1)) if n else np.zeros(0)
    rolling = nu[:, :2] @ plant.constraints.base_from_wheels.T
    log = named_log(
        robot,
        t=raw["t"],
        coords=coords,
        v=nu @ plant.S.T,
        nu=nu,
        tau=raw["tau"],
        base_velocity=raw.get("twist", rolling),
        pr=y[:, dims:],
        ee=y[:, :dims],
        ee_des=raw["ee_des"],
        y=y,
        y_des=np.column_stack([raw["ee_des"], y[:, :2]]),
        manipulability=np.sqrt(np.maximum(gram_det, 0.0)),
        sigma_min=raw["sigma_min"],
    )
    kept = RELAXATION_COLUMNS + (
        "pose_est",
        "ee_est",
        "nu_cmd",
        "base_limited",
        "base_stopped",
        "pr_plan",
        "plan_age_s",
    )
    log.update({name: raw[name].copy() for name in kept if name in raw})
    if "twist" in raw:
        log["slip"] = raw["twist"] - rolling
    if orientation is not None:
        log["ee_rotation"] = raw["ee_rotation"].reshape(n, 3, 3).copy()
        log["ee_rotation_des"] = raw["ee_rotation_des"].reshape(n, 3, 3).copy()
        log["orientation_error_rad"] = hand_angle_errors(orientation, log["ee_rotation"], log["ee_rotation_des"])
    return log
