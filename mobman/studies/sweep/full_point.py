"""One full-mode sweep point: a whole-body run of a named robot on a named path, summarized as a row.

The robot model and its preferred configuration are loaded once per worker process (:func:`robot_setup`,
a cache keyed by the robot's name: a named robot's fault-free model depends on nothing else). The
payload and wheel-radius faults never touch the cached robot: :func:`mobman.sim.full_loop.build_full_mode`
makes the plant's and the controller's copies from it (:func:`mobman.sim.faults.with_payload`,
:func:`mobman.sim.faults.with_wheel_radius`), which takes milliseconds.

The preferred configuration of a spatial arm is a numeric optimum whose last digits depend on the BLAS
(its thread count, the CPU's kernels): Dask's workers, which run with one BLAS thread, find an arm
posture 1e-4 rad away from a process pool's. So :func:`with_preferred` lets the client compute it once
and send it with every point, and every worker starts the same run.
"""

from __future__ import annotations

import dataclasses
import functools
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from mobman.control.gains import Gains
from mobman.control.whole_body import CoordinationGains
from mobman.core.model import FORCE_UNIT, TORQUE_UNIT
from mobman.core.preferred import PreferredConfiguration
from mobman.description.limits import RobotLimits, urdf_limits
from mobman.errors import MobmanError, NearSingularWarning
from mobman.sim.actuation import ActuationOptions
from mobman.sim.faults import Faults
from mobman.sim.metrics import check_limits, manipulability_ratio, peak_efforts
from mobman.sim.options import SimulationOptions
from mobman.sim.results import SimulationResult
from mobman.sim.sensing import SensingOptions
from mobman.sim.simulation import Simulation, build_full_mode
from mobman.studies.interaction import errors_after
from mobman.studies.scenarios import WholeBodySetup, named_path, whole_body_setup
from mobman.studies.sweep.failures import failure_cells
from mobman.studies.sweep.schema import FULL_COLUMNS, canonical_point, point_id

#: Log one control sample in this many (errors, peaks and limit checks are taken over the logged samples).
FULL_LOG_EVERY = 10
#: A sample counts as near-singular when sigma_min(Phi) is below this [m/rad] (the controller's damping starts).
NEAR_SINGULAR = 1e-2


@functools.lru_cache(maxsize=8)
def robot_setup(robot: str) -> WholeBodySetup:
    """The named robot, its preferred configuration and output dimension, loaded once per process."""
    return whole_body_setup(robot)


@functools.lru_cache(maxsize=8)
def robot_limits(robot: str) -> RobotLimits:
    """The URDF limits of the named robot, read once per process."""
    return urdf_limits(robot_setup(robot).robot)


def with_preferred(points: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The full-mode ``points`` with their robot's preferred configuration under the key ``"preferred"``.

    The configuration is computed in this process, once per robot; :func:`run_full_point` then uses it instead of its
    own.
    """
    return [{**p, "preferred": robot_setup(str(p["robot"])).preferred} for p in points]


def _setup_of(point: Mapping[str, Any], robot: str) -> WholeBodySetup:
    """The cached setup of ``robot`` with the preferred configuration the point brings, if it brings one."""
    setup = robot_setup(robot)
    preferred = point.get("preferred")
    if isinstance(preferred, PreferredConfiguration) and preferred is not setup.preferred:
        return dataclasses.replace(setup, preferred=preferred)
    return setup


def faults_of(values: Mapping[str, Any]) -> Faults:
    """The :class:`Faults` of a point: noise [m, rad] and [rad/s] from ``noise_seed``, payload [kg], radius error."""
    return Faults(
        coordinate_noise=float(values["coordinate_noise"]),
        rate_noise=float(values["rate_noise"]),
        seed=int(values["noise_seed"]),
        payload_kg=float(values["payload_kg"]),
        wheel_radius_error=float(values["wheel_radius_error"]),
    )


def gains_of(values: Mapping[str, Any]) -> CoordinationGains:
    """The :class:`CoordinationGains` of a point: end effector and Pr [1/s^2], [1/s], posture [1/s^2], [1/s]."""
    return CoordinationGains(
        end_effector=Gains(float(values["ee_kp"]), float(values["ee_kd"])),
        reference_point=Gains(float(values["pr_kp"]), float(values["pr_kd"])),
        posture_kp=float(values["posture_kp"]),
        posture_kd=float(values["posture_kd"]),
    )


def run_full_point(point: Mapping[str, Any]) -> dict[str, Any]:
    """Simulate one full-mode sweep point and return its row (every column of :data:`FULL_COLUMNS`).

    A run that fails with a :class:`MobmanError` gives ``status="failed"``, ``outcome="failed"``, the
    error's class and message and ``failed_at_s`` [s]; its metrics are ``None``. ``simulation_wall_s`` is
    the time of building and running the simulation [s], ``wall_time_s`` that of the whole call (with the
    robot's loading when this process has not loaded it yet).
    """
    started = time.perf_counter()
    values = canonical_point(point)
    row: dict[str, Any] = dict.fromkeys(FULL_COLUMNS)
    row.update(values)
    row["index"] = int(point["index"]) if point.get("index") is not None else None
    row["point_id"] = point.get("point_id") or point_id(values)
    try:
        simulation = full_simulation(values, _setup_of(point, values["robot"]))
        sim_started = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", NearSingularWarning)  # recorded as near_singular_share instead
                result = simulation().run()
        finally:
            row["simulation_wall_s"] = time.perf_counter() - sim_started
        row.update(full_metrics(result, values["settle_time_s"], robot_limits(values["robot"])))
    except MobmanError as exc:
        row.update(failure_cells(exc), outcome="failed")
    row["wall_time_s"] = time.perf_counter() - started
    return row


def full_simulation(values: Mapping[str, Any], setup: WholeBodySetup | None = None) -> Callable[[], Simulation]:
    """What builds the whole-body simulation of ``values`` (a full-mode point's canonical values).

    The robot comes from ``setup`` (default: the per-process cache), the path, gains, faults and interface from the
    point.
    """
    setup = setup if setup is not None else robot_setup(values["robot"])
    path = named_path(values["path"], setup.start_point(), speed_m_s=values["speed_m_s"], seed=values["path_seed"])
    options = SimulationOptions(
        duration_s=values["duration_s"], control_rate_hz=values["control_rate_hz"], log_every=FULL_LOG_EVERY
    )
    return functools.partial(
        build_full_mode, setup.robot, path, setup.preferred.reference_point_m, preferred_arm_q=setup.preferred.arm_q,
        ee_dims=setup.ee_dims, gains=gains_of(values), coordination=values["coordination"], options=options,
        faults=faults_of(values), limits=robot_limits(values["robot"]) if values["limits"] == "urdf" else None,
        limit_handling=values["limit_handling"], plant=values["plant"],
        actuation=ActuationOptions(mode=values["actuation"]), sensing=SensingOptions(odometry=values["odometry"]),
    )  # fmt: skip


def full_metrics(result: SimulationResult, settle_time_s: float, limits: RobotLimits) -> dict[str, Any]:
    """The cells of an ``ok`` full-mode row.

    They are the errors after ``settle_time_s`` [m], manipulability, peak efforts per joint group, and the run judged
    against ``limits`` (the URDF's, whatever limits the run had).
    """
    ee_rms, ee_max, pr_rms = errors_after(result, settle_time_s)
    check = check_limits(result, limits)
    limited = result.log.get("limited")
    cells: dict[str, Any] = {
        "status": "ok",
        "error_type": "",
        "error": "",
        "outcome": "within limits" if check.total == 0 else "limits broken",
        "ee_rms_after_settle_m": ee_rms,
        "ee_max_after_settle_m": ee_max,
        "ee_final_m": float(np.linalg.norm(result["ee"][-1] - result["ee_des"][-1])),
        "pr_rms_after_settle_m": pr_rms,
        "min_manipulability_ratio": float(manipulability_ratio(result).min()),
        **group_peaks(result),
        "limit_violations": check.total,
        "torque_violations": check.torque_violations,
        "rate_violations": check.rate_violations,
        "position_violations": check.position_violations,
        "worst_effort_ratio": check.worst_torque_ratio,
        "worst_rate_ratio": check.worst_rate_ratio,
        "worst_position_excess": check.worst_position_excess,
        "qp_active_share": None if limited is None else float(np.mean(limited)),
        "near_singular_share": float(np.mean(result["sigma_min"] < NEAR_SINGULAR)),
        "backend": _law_backend(result),
    }
    return cells


def _law_backend(result: SimulationResult) -> str:
    """Who computed the run's law ("python" or "native"; "" for a log without a full-mode record)."""
    backends = result.info.backends if result.info is not None else None
    return backends.law if backends is not None else ""


def group_peaks(result: SimulationResult) -> dict[str, float | None]:
    """The largest |tau| of the wheels [N m], of the revolute arm joints [N m] and of the prismatic arm joints [N].

    ``None`` for a group the robot does not have.
    """
    robot = result.rebuilt_robot()
    units = robot.actuated_units()
    tau = result["tau"]
    wheels = peak_efforts(tau[:, :2], units[:2])
    arm = peak_efforts(tau[:, 2:], units[2:])
    return {
        "wheel_peak_torque_nm": wheels[TORQUE_UNIT],
        "arm_peak_torque_nm": arm[TORQUE_UNIT],
        "arm_peak_force_n": arm[FORCE_UNIT],
    }
