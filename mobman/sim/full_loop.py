"""Whole-body coordination on the coupled model: the full reduced dynamics of the robot (arm and
platform coupled) driven by :class:`mobman.control.WholeBodyController`.

Each control period the path is read at the current time only, the sensor measures the state,
the law computes the torques (clipped at the URDF efforts when ``faults.torque_saturation``), the
sample is logged with the true outputs, and the plant is integrated (RK4) with the torques held.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman._validation import finite_array
from mobman.backends.native.model import native_model
from mobman.control.constrained import LimitedWholeBodyController, LimitOptions
from mobman.control.whole_body import Compensation, Coordination, CoordinationGains, WholeBodyController
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.core.outputs import OutputMap
from mobman.core.preferred import manipulability
from mobman.description.limits import RobotLimits
from mobman.errors import InputError
from mobman.paths import PathSource, checked_sample
from mobman.sim.faults import Faults, Sensor, controller_robot, plant_robot, torque_limits
from mobman.sim.logs import RowRecorder, named_log
from mobman.sim.options import SimulationOptions, check_finite
from mobman.sim.plants import NativePlant, Plant, make_plant
from mobman.sim.runner import Simulation, Step, common_metadata

LimitHandling = Literal["qp", "clip"]
LIMIT_HANDLINGS: tuple[str, ...] = ("qp", "clip")


@dataclasses.dataclass(frozen=True)
class _FullParts:
    """What the full-mode step needs besides the :class:`Simulation`'s own parts."""

    path: PathSource
    dims: int
    truth: OutputMap
    limits: FloatArray | None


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
    metadata: Mapping[str, Any] | None = None,
) -> Simulation:
    """Whole-body coordination on the coupled model, built: inspect its parts, then call :meth:`Simulation.run`.

    The plant is the full reduced dynamics of ``robot`` (arm and platform
    coupled); inputs are the wheel and arm torques. The end effector tracks
    ``path``; Pr tracks the end effector.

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
        metadata: extra entries for the result's metadata.
    """
    opts = options or SimulationOptions()
    faults = faults or Faults()
    pref = finite_array("preferred_arm_q", preferred_arm_q, (robot.n_arm,))
    dims = ee_dims if ee_dims is not None else (2 if robot.arm_is_planar() else 3)
    if dims not in (2, 3):
        raise InputError(f"ee_dims must be 2 or 3, got {dims}")
    pr_platform = finite_array("reference_point_m", reference_point_m, (2,))
    if limit_handling not in LIMIT_HANDLINGS:
        raise InputError(f"limit_handling must be one of {LIMIT_HANDLINGS}, got {limit_handling!r}")
    plant = make_plant(ReducedDynamics(plant_robot(robot, faults), "full"), opts.backend)
    model_dyn = ReducedDynamics(controller_robot(robot, faults), "full")
    controller = WholeBodyController(
        model_dyn,
        pr_platform,
        ee_dims=dims,
        gains=gains,
        preferred_arm_q=pref,
        weight=weight,
        compensation=compensation,
        coordination=coordination,
        native=native_model(model_dyn.robot, model_dyn.S, opts.backend) if isinstance(plant, NativePlant) else None,
    )
    law: WholeBodyController | LimitedWholeBodyController = controller
    if limits is not None and limit_handling == "qp":
        law = LimitedWholeBodyController(controller, limits, dt_s=opts.dt_s, options=limit_options)
    truth = _truth_outputs(controller, plant, faults)
    coords0 = (
        robot.neutral_coordinates(arm=pref)
        if initial_coords is None
        else finite_array("initial_coords", initial_coords, (robot.nv,))
    )
    meta = _full_metadata(robot, pr_platform, opts, metadata, controller, plant, faults, weight, dims)
    meta.update(
        limits=None if limits is None else limits.as_metadata(), limit_handling=limit_handling if limits else None
    )
    recorder = _recorder(robot, plant, dims, opts, relaxed=law is not controller)
    parts = _FullParts(path, dims, truth, _effort_limits(robot, faults, limits))
    return Simulation(
        mode="full",
        robot=robot,
        plant=plant,
        controller=law,
        sensor=Sensor(faults),
        recorder=recorder,
        options=opts,
        metadata=meta,
        initial_state=np.concatenate([coords0, np.zeros(robot.n_nu)]),  # (coords, nu) as one vector
        make_step=functools.partial(_make_full_step, parts),
    )


def _truth_outputs(controller: WholeBodyController, plant: Plant, faults: Faults) -> OutputMap:
    """The outputs as they really are: the controller's map, or the plant's when its model differs."""
    if faults == Faults():
        return controller.outputs
    return OutputMap(plant.dynamics.robot, controller.outputs.outputs, plant.dynamics.S)


def _recorder(
    robot: MobileManipulator, plant: Plant, dims: int, opts: SimulationOptions, *, relaxed: bool
) -> RowRecorder:
    """The log's raw columns (with the limited law's relaxation when ``relaxed``) and their named log."""
    columns = {"t": 1, "coords": robot.nv, "nu": robot.n_nu, "tau": robot.n_nu, "y": dims + 2, "ee_des": dims}
    columns.update({"ee_jacobian": dims * robot.n_arm, "sigma_min": 1})
    if relaxed:
        columns.update(dict.fromkeys(RELAXATION_COLUMNS, 1))
    return RowRecorder(opts.n_logged, columns, functools.partial(_full_log, robot, plant.dynamics, dims))


def _full_metadata(
    robot: MobileManipulator,
    pr_platform: FloatArray,
    opts: SimulationOptions,
    extra: Mapping[str, Any] | None,
    controller: WholeBodyController,
    plant: Plant,
    faults: Faults,
    weight: ArrayLike | None,
    dims: int,
) -> dict[str, Any]:
    meta = common_metadata(robot, "full", pr_platform, opts, extra)
    g = controller.gains
    pref = controller.preferred_arm_q
    data = robot.create_data()
    meta.update(
        {
            "backend": plant.backend,
            "compensation": controller.compensation,
            "coordination": controller.coordination,
            "ee_dims": dims,
            "gains": {
                "end_effector": g.end_effector.as_dict(),
                "reference_point": g.reference_point.as_dict(),
                "posture_kp": g.posture_kp,
                "posture_kd": g.posture_kd,
            },
            "preferred_arm_q": pref.tolist(),
            "max_manipulability": manipulability(
                robot, data, robot.configuration(robot.neutral_coordinates(arm=pref)), dims
            ),
            "redundant": controller.redundant,
            "weight": "identity" if weight is None else np.asarray(weight).tolist(),
            "faults": {**dataclasses.asdict(faults), "description": faults.describe()},
        }
    )
    return meta


def _make_full_step(parts: _FullParts, sim: Simulation, near_singular: list[float]) -> Step:
    """The full-mode control period."""
    controller: WholeBodyController | LimitedWholeBodyController = sim.controller
    relaxed = isinstance(controller, LimitedWholeBodyController)
    plant: Plant = sim.plant
    sensor: Sensor = sim.sensor
    robot, opts = sim.robot, sim.options
    path, dims, truth, limits = parts.path, parts.dims, parts.truth, parts.limits
    n, arm_v, s_matrix = robot.nv, robot.arm_v_indices, plant.dynamics.S
    state = [sim.initial_state]
    exact_sensor = not sensor.faults.noisy
    configuration, plant_step = plant.configuration, plant.step
    dt, n_steps, log_every, substeps = opts.dt_s, opts.n_steps, opts.log_every, opts.substeps
    sigma_warning, add_parts = opts.sigma_warning, sim.recorder.add_parts

    def step(k: int, t: float) -> None:
        x = state[0]
        coords, nu = x[:n], x[n:]
        target = checked_sample(path, t, dims)
        q = configuration(coords)
        if exact_sensor:
            ctrl = controller.compute(q, nu, target, coords)
        else:
            seen_coords, seen_nu = sensor.measure(coords, nu)
            ctrl = controller.compute(configuration(seen_coords), seen_nu, target, seen_coords)
        tau = ctrl.tau if limits is None else np.clip(ctrl.tau, -limits, limits)
        if ctrl.sigma_min < sigma_warning:
            near_singular.append(t)
        if k % log_every == 0 or k == n_steps:
            out = ctrl.outputs if truth is controller.outputs else truth.evaluate(q, s_matrix.dot(nu))
            ee_jac = out.jacobian[:dims, arm_v].ravel()
            row = (t, coords, nu, tau, out.y, target.position, ee_jac, ctrl.sigma_min)
            add_parts(row + ctrl.relaxation if relaxed else row)
        if k < n_steps:
            new, bounded = plant_step(x, tau, dt, substeps)
            if not bounded:  # an entry beyond DIVERGENCE_BOUND or NaN; the exact test follows
                check_finite(t + dt, new)
            state[0] = new

    return step


#: Log columns of the limited law, one per field of :class:`mobman.control.constrained.Relaxation`.
RELAXATION_COLUMNS = ("limited", "ee_relaxation_m_s2", "pr_relaxation_m_s2", "soft_violation")


def _effort_limits(robot: MobileManipulator, faults: Faults, limits: RobotLimits | None) -> FloatArray | None:
    """Where the plant's actuators saturate [N m or N], per joint of nu; None when they do not."""
    if limits is not None:
        return limits.joints.arrays()[0]
    return torque_limits(robot) if faults.torque_saturation else None


def _full_log(
    robot: MobileManipulator, plant: ReducedDynamics, dims: int, raw: dict[str, FloatArray]
) -> dict[str, FloatArray]:
    """The named full-mode log from the raw columns, vectorized."""
    coords, nu, y = raw["coords"], raw["nu"], raw["y"]
    n = len(raw["t"])
    jac = raw["ee_jacobian"].reshape(n, dims, robot.n_arm)
    gram_det = np.linalg.det(jac @ jac.transpose(0, 2, 1)) if n else np.zeros(0)
    log = named_log(
        robot,
        t=raw["t"],
        coords=coords,
        v=nu @ plant.S.T,
        nu=nu,
        tau=raw["tau"],
        base_velocity=nu[:, :2] @ plant.constraints.base_from_wheels.T,
        pr=y[:, dims:],
        ee=y[:, :dims],
        ee_des=raw["ee_des"],
        y=y,
        y_des=np.column_stack([raw["ee_des"], y[:, :2]]),
        manipulability=np.sqrt(np.maximum(gram_det, 0.0)),
        sigma_min=raw["sigma_min"],
    )
    log.update({name: raw[name].copy() for name in RELAXATION_COLUMNS if name in raw})
    return log
